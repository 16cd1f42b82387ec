// A small blocking HTTP/1.1 client for the tests (one connection per call),
// a raw-bytes exchange for malformed requests, and a Server-Sent Events reader.
#pragma once

#include <chrono>
#include <map>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace peridyn::test {

struct HttpResult {
    int status = 0;
    std::map<std::string, std::string> headers;  // lower-case names
    std::string body;
    nlohmann::json json() const { return nlohmann::json::parse(body); }
    // By value, so a range-for over it does not outlive the parsed body.
    nlohmann::json items() const { return json().at("items"); }
    std::string header(const std::string& name) const {
        auto it = headers.find(name);
        return it == headers.end() ? std::string() : it->second;
    }
};

class Client {
public:
    explicit Client(unsigned short port, std::string token = {}) : port_(port), token_(std::move(token)) {}
    HttpResult request(const std::string& method, const std::string& target, const std::string& body = {},
                       const std::map<std::string, std::string>& headers = {}) const;
    HttpResult get(const std::string& target) const { return request("GET", target); }
    HttpResult post(const std::string& target, const nlohmann::json& body,
                    const std::map<std::string, std::string>& headers = {}) const {
        return request("POST", target, body.dump(), headers);
    }
    HttpResult del(const std::string& target) const { return request("DELETE", target); }

private:
    unsigned short port_;
    std::string token_;
};

// Sends bytes as they are and returns everything the server answers before it
// closes or timeout passes.
std::string raw_exchange(unsigned short port, const std::string& bytes, double timeout_s = 5,
                         double pause_before_read_s = 0);

struct SseEvent {
    std::string id, event, data;
    bool comment = false;  // a ": ..." line (heartbeat)
};

class SseClient {
public:
    SseClient(unsigned short port, const std::string& target, const std::map<std::string, std::string>& headers = {});
    ~SseClient();
    int status() const { return status_; }
    const std::string& content_type() const { return content_type_; }
    // The next event or comment; nullopt on timeout or when the server closed.
    std::optional<SseEvent> next(double timeout_s = 10);
    bool closed() const { return closed_; }

private:
    bool fill(std::chrono::steady_clock::time_point deadline);
    int fd_ = -1;
    int status_ = 0;
    std::string content_type_;
    std::string buffer_;
    bool closed_ = false;
};

}  // namespace peridyn::test
