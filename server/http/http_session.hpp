// One HTTP/1.1 connection: a strand, a time-out armed before every read and
// write, explicit header and body limits, keep-alive. A request for an event
// stream hands the socket over to an SseStream.
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <optional>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "http/problem.hpp"
#include "http/router.hpp"

namespace peridyn::server {

struct HttpServices;

class HttpSession : public std::enable_shared_from_this<HttpSession> {
public:
    HttpSession(boost::asio::ip::tcp::socket&& socket, HttpServices& services);
    ~HttpSession();
    void run();
    // Answers 503 and closes; for connections over the limit.
    void refuse();

private:
    void read_header();
    void on_header(boost::beast::error_code ec, std::size_t bytes);
    void read_body();
    void on_body(boost::beast::error_code ec, std::size_t bytes);
    void respond(const Request& request, Reply&& reply, const std::string& route,
                 std::chrono::steady_clock::time_point started);
    void account(const Request& request, const std::string& route, unsigned status,
                 std::chrono::steady_clock::time_point started);
    void answer_read_error(boost::beast::error_code ec);
    void send(Response&& response, bool close);
    void on_write(bool close, boost::beast::error_code ec, std::size_t bytes);
    // Stops sending, then reads what the peer still sends for a moment, so an
    // early error answer is not lost to a reset.
    void linger_close();
    void on_linger(boost::beast::error_code ec, std::size_t bytes);

    boost::beast::tcp_stream stream_;
    HttpServices& services_;
    boost::beast::flat_buffer buffer_;
    std::optional<boost::beast::http::request_parser<boost::beast::http::string_body>> parser_;
    std::shared_ptr<Response> response_;
    std::shared_ptr<boost::beast::http::response<boost::beast::http::empty_body>> continue_;
    std::array<char, 4096> scratch_{};
    bool first_request_ = true;
    bool peer_is_loopback_ = false;
};

}  // namespace peridyn::server
