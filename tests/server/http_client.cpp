#include "http_client.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <stdexcept>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

namespace peridyn::test {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;

namespace {
int connect_loopback(unsigned short port) {
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(port);
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
        close(fd);
        throw std::runtime_error("cannot connect to 127.0.0.1:" + std::to_string(port));
    }
    return fd;
}

void send_all(int fd, const std::string& bytes) {
    std::size_t sent = 0;
    while (sent < bytes.size()) {
        auto n = ::send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
        if (n <= 0) return;  // the server may close early (413); what it said is still readable
        sent += static_cast<std::size_t>(n);
    }
}
}  // namespace

HttpResult Client::request(const std::string& method, const std::string& target, const std::string& body,
                           const std::map<std::string, std::string>& headers) const {
    net::io_context io;
    net::ip::tcp::socket socket(io);
    socket.connect({net::ip::make_address("127.0.0.1"), port_});
    timeval tv{30, 0};
    setsockopt(socket.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);

    http::request<http::string_body> req{http::string_to_verb(method), target, 11};
    req.set(http::field::host, "127.0.0.1");
    if (!token_.empty()) req.set(http::field::authorization, "Bearer " + token_);
    if (!body.empty()) req.set(http::field::content_type, "application/json");
    for (const auto& [name, value] : headers) req.set(name, value);
    req.body() = body;
    req.prepare_payload();
    http::write(socket, req);

    beast::flat_buffer buffer;
    http::response_parser<http::string_body> parser;
    parser.body_limit(1ull << 30);
    parser.skip(method == "HEAD");
    http::read(socket, buffer, parser);
    auto& res = parser.get();
    HttpResult result;
    result.status = res.result_int();
    for (const auto& field : res) {
        std::string name(field.name_string());
        std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
        result.headers[name] = std::string(field.value());
    }
    result.body = std::move(res.body());
    beast::error_code ignored;
    socket.shutdown(net::ip::tcp::socket::shutdown_both, ignored);
    return result;
}

std::string raw_exchange(unsigned short port, const std::string& bytes, double timeout_s, double pause_before_read_s) {
    int fd = connect_loopback(port);
    send_all(fd, bytes);
    if (pause_before_read_s > 0) usleep(static_cast<useconds_t>(pause_before_read_s * 1e6));
    std::string answer;
    auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    for (;;) {
        auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
        if (left.count() <= 0) break;
        pollfd p{fd, POLLIN, 0};
        if (poll(&p, 1, static_cast<int>(left.count())) <= 0) break;
        char buf[8192];
        auto n = recv(fd, buf, sizeof buf, 0);
        if (n <= 0) break;
        answer.append(buf, static_cast<std::size_t>(n));
    }
    close(fd);
    return answer;
}

SseClient::SseClient(unsigned short port, const std::string& target, const std::map<std::string, std::string>& headers) {
    fd_ = connect_loopback(port);
    std::string request = "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nAccept: text/event-stream\r\n";
    for (const auto& [name, value] : headers) request += name + ": " + value + "\r\n";
    request += "\r\n";
    send_all(fd_, request);
    auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (buffer_.find("\r\n\r\n") == std::string::npos) {
        if (!fill(deadline)) break;
    }
    auto end = buffer_.find("\r\n\r\n");
    if (end == std::string::npos) return;
    std::string head = buffer_.substr(0, end);
    buffer_.erase(0, end + 4);
    if (head.size() > 12) status_ = std::stoi(head.substr(9, 3));
    std::string lowered = head;
    std::transform(lowered.begin(), lowered.end(), lowered.begin(), [](unsigned char c) { return std::tolower(c); });
    auto ct = lowered.find("content-type:");
    if (ct != std::string::npos) {
        auto eol = head.find("\r\n", ct);
        content_type_ = head.substr(ct + 14, eol - ct - 14);
    }
    if (status_ != 200) buffer_.clear();  // a problem body, not events
}

SseClient::~SseClient() {
    if (fd_ >= 0) close(fd_);
}

bool SseClient::fill(std::chrono::steady_clock::time_point deadline) {
    if (closed_) return false;
    auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left.count())) <= 0) return false;
    char buf[16384];
    auto n = recv(fd_, buf, sizeof buf, 0);
    if (n <= 0) {
        closed_ = true;
        return false;
    }
    buffer_.append(buf, static_cast<std::size_t>(n));
    return true;
}

std::optional<SseEvent> SseClient::next(double timeout_s) {
    auto deadline = std::chrono::steady_clock::now() +
                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(timeout_s));
    for (;;) {
        auto end = buffer_.find("\n\n");
        if (end != std::string::npos) {
            std::string block = buffer_.substr(0, end);
            buffer_.erase(0, end + 2);
            SseEvent e;
            std::size_t start = 0;
            bool any_field = false;
            while (start <= block.size()) {
                auto eol = block.find('\n', start);
                if (eol == std::string::npos) eol = block.size();
                std::string line = block.substr(start, eol - start);
                start = eol + 1;
                if (line.empty()) continue;
                if (line[0] == ':') {
                    e.comment = true;
                    continue;
                }
                auto colon = line.find(':');
                std::string field = line.substr(0, colon);
                std::string value = colon == std::string::npos ? "" : line.substr(colon + 1);
                if (!value.empty() && value[0] == ' ') value.erase(0, 1);
                if (field == "id") e.id = value;
                else if (field == "event") e.event = value;
                else if (field == "data") e.data += value;
                else continue;
                any_field = true;
            }
            if (any_field || e.comment) {
                if (any_field) e.comment = false;
                return e;
            }
            continue;  // "retry:" only
        }
        if (!fill(deadline)) return std::nullopt;
    }
}

}  // namespace peridyn::test
