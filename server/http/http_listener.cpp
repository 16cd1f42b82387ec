#include "http/http_listener.hpp"

#include <charconv>
#include <iostream>
#include <stdexcept>

#include <boost/asio/strand.hpp>

#include "http/http_services.hpp"
#include "http/http_session.hpp"

namespace peridyn::server {

namespace net = boost::asio;
namespace beast = boost::beast;
using net::ip::tcp;

tcp::endpoint parse_listen_address(const std::string& text) {
    auto colon = text.rfind(':');
    if (colon == std::string::npos) throw std::invalid_argument("--listen wants HOST:PORT, got `" + text + "`");
    std::string host = text.substr(0, colon), port_text = text.substr(colon + 1);
    if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
    if (host.empty() || host == "localhost") host = "127.0.0.1";
    unsigned port = 0;
    auto [end, ec] = std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
    if (ec != std::errc() || end != port_text.data() + port_text.size() || port > 65535) {
        throw std::invalid_argument("--listen: bad port `" + port_text + "`");
    }
    beast::error_code address_ec;
    auto address = net::ip::make_address(host, address_ec);
    if (address_ec) throw std::invalid_argument("--listen: bad address `" + host + "`: " + address_ec.message());
    return {address, static_cast<unsigned short>(port)};
}

HttpListener::HttpListener(net::io_context& io, const tcp::endpoint& endpoint,
                           HttpServices& services)
    : io_(io), acceptor_(net::make_strand(io)), services_(services) {
    acceptor_.open(endpoint.protocol());
    acceptor_.set_option(net::socket_base::reuse_address(true));
    acceptor_.bind(endpoint);
    acceptor_.listen(net::socket_base::max_listen_connections);
}

void HttpListener::run() { accept(); }

void HttpListener::stop() {
    net::post(acceptor_.get_executor(), [self = shared_from_this()] {
        beast::error_code ignored;
        self->acceptor_.close(ignored);
    });
}

void HttpListener::accept() {
    acceptor_.async_accept(net::make_strand(io_), beast::bind_front_handler(&HttpListener::on_accept, shared_from_this()));
}

void HttpListener::on_accept(beast::error_code ec, tcp::socket socket) {
    if (ec == net::error::operation_aborted || !acceptor_.is_open()) return;
    if (!ec) {
        auto session = std::make_shared<HttpSession>(std::move(socket), services_);
        if (services_.open_connections > services_.limits.max_connections) {
            session->refuse();
        } else {
            session->run();
        }
    } else {
        std::cerr << "peridynd: accept: " << ec.message() << std::endl;
    }
    accept();
}

}  // namespace peridyn::server
