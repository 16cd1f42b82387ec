#include "jobs/event_hub.hpp"

namespace peridyn::server {

std::unique_ptr<EventHub::Subscription> EventHub::subscribe(std::int64_t topic, Callback callback) {
    std::lock_guard lock(mutex_);
    auto id = next_id_++;
    topics_[topic][id] = std::move(callback);
    return std::make_unique<Subscription>(*this, topic, id);
}

void EventHub::unsubscribe(std::int64_t topic, std::uint64_t id) {
    std::lock_guard lock(mutex_);
    auto it = topics_.find(topic);
    if (it == topics_.end()) return;
    it->second.erase(id);
    if (it->second.empty()) topics_.erase(it);
}

void EventHub::publish(const StoredEvent& event) {
    std::lock_guard lock(mutex_);
    auto it = topics_.find(event.topic);
    if (it == topics_.end()) return;
    auto shared = std::make_shared<const LiveEvent>(event);
    for (auto& [id, callback] : it->second) callback(shared);
}

void EventHub::publish(const std::vector<StoredEvent>& events) {
    for (const auto& e : events) publish(e);
}

void EventHub::broadcast_shutdown() {
    std::lock_guard lock(mutex_);
    for (auto& [topic, subscribers] : topics_) {
        auto event = std::make_shared<const LiveEvent>(StoredEvent{topic, 0, "shutdown", "{}"});
        for (auto& [id, callback] : subscribers) callback(event);
    }
}

std::size_t EventHub::subscriber_count() const {
    std::lock_guard lock(mutex_);
    std::size_t n = 0;
    for (const auto& [topic, subscribers] : topics_) n += subscribers.size();
    return n;
}

}  // namespace peridyn::server
