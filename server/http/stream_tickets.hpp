// Stream tickets: what a browser's EventSource, which cannot send an Authorization
// header, presents in the URL instead of the bearer token. A caller who authenticated
// with the token asks for one (POST /api/v1/stream-tickets); it opens one event
// stream, once, within its lifetime, as the token it was issued under: revoking that
// token voids its tickets. A ticket a proxy writes to its access log is spent or
// expired by the time anyone reads the log; the token itself never reaches a URL.
#pragma once

#include <chrono>
#include <cstddef>
#include <functional>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>

namespace peridyn::server {

class StreamTickets {
public:
    using Clock = std::chrono::steady_clock;
    using Now = std::function<Clock::time_point()>;

    static constexpr std::chrono::seconds kDefaultLifetime{30};
    static constexpr std::size_t kDefaultMaxOutstanding = 10000;

    // Thrown by issue() while max_outstanding unspent, unexpired tickets exist.
    struct TooMany : std::runtime_error {
        using std::runtime_error::runtime_error;
    };

    struct Issued {
        std::string ticket;
        std::chrono::seconds expires_in;
    };

    // now: the clock tickets expire by (tests pass their own).
    explicit StreamTickets(std::chrono::seconds lifetime = kDefaultLifetime,
                           std::size_t max_outstanding = kDefaultMaxOutstanding,
                           Now now = Clock::now);

    // A new ticket for the caller who authenticated with the token of this SHA-256.
    Issued issue(const std::string& token_sha256);

    // The SHA-256 of the token the ticket was issued under, if the ticket is known,
    // unspent and unexpired; the ticket is spent either way.
    std::optional<std::string> redeem(std::string_view ticket);

    std::size_t outstanding();

private:
    struct Entry {
        std::string token_sha256;
        Clock::time_point expires_at;
    };
    void forget_expired(Clock::time_point now);  // with mutex_ held

    std::chrono::seconds lifetime_;
    std::size_t max_outstanding_;
    Now now_;
    std::mutex mutex_;
    std::unordered_map<std::string, Entry> by_ticket_sha256_;
};

}  // namespace peridyn::server
