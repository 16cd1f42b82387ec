// In-memory fan-out of committed events to the SSE streams that follow a
// topic (a job id, or 0 for the job list). Publishing never blocks on a
// client: a subscriber's callback only posts onto its own strand. Each event
// is framed for SSE once, and every stream sends those same bytes.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "store/store.hpp"

namespace peridyn::server {

// "id: N\nevent: KIND\ndata: JSON\n\n" (no id line for unstored events).
std::string sse_frame(const StoredEvent& event);
// A job's state event into succeeded, failed or cancelled.
bool is_final_state(const StoredEvent& event);

// A published event, with its SSE frame and what a stream needs to know of it.
struct LiveEvent {
    explicit LiveEvent(StoredEvent e)
        : event(std::move(e)),
          frame(std::make_shared<const std::string>(sse_frame(event))),
          final_state(is_final_state(event)) {}
    StoredEvent event;
    std::shared_ptr<const std::string> frame;
    bool final_state;
};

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
