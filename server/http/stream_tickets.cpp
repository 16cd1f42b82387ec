#include "http/stream_tickets.hpp"

#include <utility>

#include "http/auth.hpp"

namespace peridyn::server {

StreamTickets::StreamTickets(std::chrono::seconds lifetime, std::size_t max_outstanding, Now now)
    : lifetime_(lifetime), max_outstanding_(max_outstanding), now_(std::move(now)) {}

StreamTickets::Issued StreamTickets::issue(const std::string& token_sha256) {
    // Random like a token, kept only as its hash like a token.
    auto ticket = generate_token();
    const auto now = now_();
    std::lock_guard lock(mutex_);
    forget_expired(now);
    if (by_ticket_sha256_.size() >= max_outstanding_)
        throw TooMany(std::to_string(by_ticket_sha256_.size()) +
                      " stream tickets are outstanding (at most " +
                      std::to_string(max_outstanding_) + "); open the streams or wait " +
                      std::to_string(lifetime_.count()) + " s for them to expire");
    by_ticket_sha256_[sha256_hex(ticket)] = Entry{token_sha256, now + lifetime_};
    return {std::move(ticket), lifetime_};
}

std::optional<std::string> StreamTickets::redeem(std::string_view ticket) {
    if (ticket.empty() || ticket.size() > 256) return std::nullopt;
    const auto key = sha256_hex(ticket);
    const auto now = now_();
    std::lock_guard lock(mutex_);
    auto found = by_ticket_sha256_.find(key);
    if (found == by_ticket_sha256_.end()) return std::nullopt;
    auto entry = std::move(found->second);
    by_ticket_sha256_.erase(found);
    if (now >= entry.expires_at) return std::nullopt;
    return std::move(entry.token_sha256);
}

std::size_t StreamTickets::outstanding() {
    std::lock_guard lock(mutex_);
    forget_expired(now_());
    return by_ticket_sha256_.size();
}

void StreamTickets::forget_expired(Clock::time_point now) {
    std::erase_if(by_ticket_sha256_, [&](const auto& kv) { return now >= kv.second.expires_at; });
}

}  // namespace peridyn::server
