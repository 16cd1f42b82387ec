// A stored event as an event stream sends it (text/event-stream). The job
// machinery publishes events through the event hub and the HTTP layer's streams
// send them; both speak of them in these terms, so neither depends on the other.
#pragma once

#include <memory>
#include <string>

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

}  // namespace peridyn::server
