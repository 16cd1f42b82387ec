#include "store/event_frame.hpp"

#include <nlohmann/json.hpp>

namespace peridyn::server {

std::string sse_frame(const StoredEvent& e) {
    std::string frame;
    frame.reserve(e.data.size() + 40);
    if (e.seq > 0) frame += "id: " + std::to_string(e.seq) + "\n";
    frame += "event: " + e.kind + "\n";
    // The data is JSON without raw newlines (nlohmann's dump escapes them).
    frame += "data: " + e.data + "\n\n";
    return frame;
}

bool is_final_state(const StoredEvent& e) {
    if (e.kind != "state") return false;
    auto data = nlohmann::json::parse(e.data, nullptr, false);
    if (!data.is_object()) return false;
    auto state = data.value("state", "");
    return state == "succeeded" || state == "failed" || state == "cancelled";
}

}  // namespace peridyn::server
