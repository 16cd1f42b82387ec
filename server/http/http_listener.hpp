// Accepts connections and gives each its own strand and HttpSession, handed
// what the listener serves (http_services.hpp).
#pragma once

#include <memory>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>

namespace peridyn::server {

struct HttpServices;

class HttpListener : public std::enable_shared_from_this<HttpListener> {
public:
    // Binds at once (throws boost::system::system_error when it cannot).
    HttpListener(boost::asio::io_context& io, const boost::asio::ip::tcp::endpoint& endpoint,
                 HttpServices& services);
    boost::asio::ip::tcp::endpoint local_endpoint() const { return acceptor_.local_endpoint(); }
    void run();
    void stop();

private:
    void accept();
    void on_accept(boost::beast::error_code ec, boost::asio::ip::tcp::socket socket);

    boost::asio::io_context& io_;
    boost::asio::ip::tcp::acceptor acceptor_;
    HttpServices& services_;
};

// "127.0.0.1:8080", "[::1]:8080", "localhost:0"; throws std::invalid_argument.
boost::asio::ip::tcp::endpoint parse_listen_address(const std::string& text);

}  // namespace peridyn::server
