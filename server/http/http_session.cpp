#include "http/http_session.hpp"

#include <chrono>
#include <iostream>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>

#include "http/http_services.hpp"
#include "http/sse_stream.hpp"

namespace peridyn::server {

namespace beast = boost::beast;
namespace net = boost::asio;
using namespace std::chrono_literals;

HttpSession::HttpSession(net::ip::tcp::socket&& socket, HttpServices& services)
    : stream_(std::move(socket)), services_(services) {
    ++services_.open_connections;
    beast::error_code ec;
    auto peer = stream_.socket().remote_endpoint(ec);
    peer_is_loopback_ = !ec && peer.address().is_loopback();
}

HttpSession::~HttpSession() { --services_.open_connections; }

void HttpSession::run() {
    net::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::read_header, shared_from_this()));
}

void HttpSession::refuse() {
    net::dispatch(stream_.get_executor(), [self = shared_from_this()] {
        auto res = problem(http::status::service_unavailable, "too many connections; try again shortly");
        res.set(http::field::retry_after, "1");
        self->send(std::move(res), true);
    });
}

void HttpSession::read_header() {
    parser_.emplace();
    parser_->header_limit(static_cast<std::uint32_t>(services_.limits.max_header_bytes));
    parser_->body_limit(services_.limits.max_body_bytes);
    const auto& limits = services_.limits;
    stream_.expires_after(first_request_ ? limits.read_timeout : limits.idle_timeout);
    http::async_read_header(stream_, buffer_, *parser_,
                            beast::bind_front_handler(&HttpSession::on_header, shared_from_this()));
}

void HttpSession::on_header(beast::error_code ec, std::size_t) {
    if (ec) return answer_read_error(ec);
    first_request_ = false;
    auto& req = parser_->get();
    if (req.version() != 10 && req.version() != 11) {
        return send(problem(http::status::http_version_not_supported, "this server speaks HTTP/1.0 and HTTP/1.1"), true);
    }
    if (beast::iequals(req[http::field::expect], "100-continue")) {
        // curl waits for this before sending a larger body.
        continue_ = std::make_shared<http::response<http::empty_body>>(http::status::continue_, req.version());
        stream_.expires_after(services_.limits.write_timeout);
        http::async_write(stream_, *continue_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
            if (ec) return self->stream_.close();
            self->read_body();
        });
        return;
    }
    read_body();
}

void HttpSession::read_body() {
    stream_.expires_after(services_.limits.read_timeout);
    http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_body, shared_from_this()));
}

void HttpSession::answer_read_error(beast::error_code ec) {
    if (ec == http::error::end_of_stream || ec == net::error::connection_reset || ec == net::error::eof) {
        beast::error_code ignored;
        stream_.socket().shutdown(net::ip::tcp::socket::shutdown_send, ignored);
        return;
    }
    // tcp_stream has already closed the socket when its timer fired.
    if (ec == beast::error::timeout) return;
    if (ec == http::error::header_limit) {
        return send(problem(http::status::request_header_fields_too_large,
                            "request headers exceed " +
                                std::to_string(services_.limits.max_header_bytes) + " bytes"),
                    true);
    }
    if (ec == http::error::body_limit) {
        return send(problem(http::status::payload_too_large,
                            "request body exceeds " +
                                std::to_string(services_.limits.max_body_bytes) + " bytes"),
                    true);
    }
    if (ec == net::error::operation_aborted) return;
    send(problem(http::status::bad_request, "malformed HTTP request: " + ec.message()), true);
}

void HttpSession::on_body(beast::error_code ec, std::size_t) {
    if (ec) return answer_read_error(ec);
    auto request = std::make_shared<Request>(parser_->release());
    auto started = std::chrono::steady_clock::now();
    if (services_.handler.answers_on_io_thread(*request)) {
        std::string route;
        Reply reply = services_.handler.handle(*request, peer_is_loopback_, route);
        return respond(*request, std::move(reply), route, started);
    }
    // Handlers read and write the store; they wait for it on a handler thread,
    // and the answer is sent from the connection's strand.
    net::post(services_.handler_threads, [self = shared_from_this(), request, started] {
        auto route = std::make_shared<std::string>();
        auto reply = std::make_shared<Reply>(
            self->services_.handler.handle(*request, self->peer_is_loopback_, *route));
        net::post(self->stream_.get_executor(), [self, request, started, route, reply] {
            self->respond(*request, std::move(*reply), *route, started);
        });
    });
}

// Every answered request, an event stream's included, is counted and (with --log-requests)
// logged once, its target with tokens and tickets redacted.
void HttpSession::account(const Request& request, const std::string& route, unsigned status,
                          std::chrono::steady_clock::time_point started) {
    services_.metrics.observe_request(
        std::string(request.method_string()), route, status,
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
    if (services_.limits.log_requests)
        std::cerr << request.method_string() << " " << loggable_target(request.target()) << " "
                  << status << "\n";
}

void HttpSession::respond(const Request& request, Reply&& reply, const std::string& route,
                          std::chrono::steady_clock::time_point started) {
    if (auto* stream = std::get_if<EventStreamRequest>(&reply)) {
        account(request, route, 200, started);
        std::make_shared<SseStream>(std::move(stream_), services_, *stream)->start();
        return;
    }
    auto& response = std::get<Response>(reply);
    account(request, route, response.result_int(), started);
    response.version(request.version());
    bool close = !request.keep_alive() || services_.shutting_down;
    if (request.method() == http::verb::head) {
        auto size = response.body().size();
        response.body().clear();
        response.content_length(size);
    }
    send(std::move(response), close);
}

void HttpSession::send(Response&& response, bool close) {
    response.set(http::field::server, "peridynd");
    response.keep_alive(!close);
    if (response.result() != http::status::no_content && response.find(http::field::content_length) == response.end()) {
        response.prepare_payload();
    }
    response_ = std::make_shared<Response>(std::move(response));
    stream_.expires_after(services_.limits.write_timeout);
    http::async_write(stream_, *response_, beast::bind_front_handler(&HttpSession::on_write, shared_from_this(), close));
}

void HttpSession::on_write(bool close, beast::error_code ec, std::size_t) {
    response_.reset();
    if (ec) return stream_.close();
    if (close) return linger_close();
    read_header();
}

void HttpSession::linger_close() {
    beast::error_code ignored;
    stream_.socket().shutdown(net::ip::tcp::socket::shutdown_send, ignored);
    stream_.expires_after(2s);
    stream_.async_read_some(net::buffer(scratch_), beast::bind_front_handler(&HttpSession::on_linger, shared_from_this()));
}

void HttpSession::on_linger(beast::error_code ec, std::size_t) {
    if (ec) return stream_.close();
    stream_.async_read_some(net::buffer(scratch_), beast::bind_front_handler(&HttpSession::on_linger, shared_from_this()));
}

}  // namespace peridyn::server
