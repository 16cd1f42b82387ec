// In-memory fan-out of committed events to the SSE streams that follow a
// topic (a job id, or 0 for the job list). Publishing never blocks on a
// client: a subscriber's callback only posts onto its own strand. Each event
// is framed for SSE once (store/event_frame.hpp), and every stream sends
// those same bytes.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "store/event_frame.hpp"
#include "store/store.hpp"

namespace peridyn::server {

class EventHub {
public:
    using Callback = std::function<void(std::shared_ptr<const LiveEvent>)>;

    class Subscription {
    public:
        Subscription(EventHub& hub, std::int64_t topic, std::uint64_t id)
            : hub_(hub), topic_(topic), id_(id) {}
        ~Subscription() { hub_.unsubscribe(topic_, id_); }
        Subscription(const Subscription&) = delete;
        Subscription& operator=(const Subscription&) = delete;

    private:
        EventHub& hub_;
        std::int64_t topic_;
        std::uint64_t id_;
    };

    std::unique_ptr<Subscription> subscribe(std::int64_t topic, Callback callback);
    void publish(const StoredEvent& event);
    void publish(const std::vector<StoredEvent>& events);
    // Tells every subscriber the server is going away (kind "shutdown").
    void broadcast_shutdown();
    std::size_t subscriber_count() const;

private:
    void unsubscribe(std::int64_t topic, std::uint64_t id);

    mutable std::mutex mutex_;
    std::uint64_t next_id_ = 1;
    std::map<std::int64_t, std::map<std::uint64_t, Callback>> topics_;
};

}  // namespace peridyn::server
