#include "http/sse_stream.hpp"

#include <boost/asio/post.hpp>
#include <boost/asio/write.hpp>
#include <chrono>
#include <nlohmann/json.hpp>

namespace peridyn::server {

namespace beast = boost::beast;
namespace net = boost::asio;

namespace {
constexpr std::size_t kMaxQueuedFrames = 20'000;  // a client this far behind is dropped
constexpr int kReplayPage = 500;

}  // namespace

SseStream::SseStream(beast::tcp_stream&& stream, HttpServices& services, EventStreamRequest request)
    : stream_(std::move(stream)),
      services_(services),
      topic_(request.topic),
      last_sent_(request.last_event_id),
      study_id_(request.study_id),
      heartbeat_(stream_.get_executor()) {
    ++services_.open_event_streams;
}

SseStream::~SseStream() { --services_.open_event_streams; }

void SseStream::start() {
    std::weak_ptr<SseStream> weak = weak_from_this();
    auto executor = stream_.get_executor();
    subscription_ =
        services_.events.subscribe(topic_, [weak, executor](std::shared_ptr<const LiveEvent> e) {
            net::post(executor, [weak, e] {
                if (auto self = weak.lock()) self->on_live(*e);
            });
        });
    if (topic_ != 0) {
        auto job = services_.store.get_job(topic_);
        finished_at_start_ = !job || job->terminal();
    }
    if (study_id_ != 0) {
        replaying_ = false;  // a study has no log of its own: its state comes first
        study_subscription_ = services_.events.subscribe(
            -study_id_, [weak, executor](std::shared_ptr<const LiveEvent> e) {
                net::post(executor, [weak, e] {
                    if (auto self = weak.lock()) self->on_live(*e);
                });
            });
    }
    enqueue(
        "HTTP/1.1 200 OK\r\n"
        "Server: peridynd\r\n"
        "Content-Type: text/event-stream; charset=utf-8\r\n"
        "Cache-Control: no-cache\r\n"
        "X-Accel-Buffering: no\r\n"
        "Connection: close\r\n\r\n"
        "retry: 2000\n\n");
    watch_peer();
    arm_heartbeat();
    if (services_.shutting_down) return end("server shutting down");
    if (study_id_ != 0) send_study(true);
}

void SseStream::send_study(bool full) {
    auto study = services_.store.get_study(study_id_);
    if (!study) return end("study deleted");
    nlohmann::json status;
    try {
        status = services_.events.study_status(*study);
    } catch (const std::exception& e) {
        return end(std::string("study unavailable: ") + e.what());
    }
    if (full) {
        study_jobs_.clear();
        for (const auto& m : status["members"])
            if (m["job_id"].is_number()) study_jobs_[m["job_id"].get<std::int64_t>()] = m["index"];
    }
    nlohmann::json data = full ? status
                               : nlohmann::json{{"id", status["id"]},
                                                {"state", status["state"]},
                                                {"progress", status["progress"]},
                                                {"counts", status["counts"]}};
    enqueue(sse_frame(StoredEvent{0, 0, "study", data.dump()}));
    const std::string state = status["state"];
    if (state == "succeeded" || state == "failed" || state == "cancelled") end("study finished");
}

std::optional<std::int64_t> SseStream::member_of(std::int64_t job_id) {
    if (auto it = study_jobs_.find(job_id); it != study_jobs_.end()) return it->second;
    if (other_jobs_.count(job_id)) return std::nullopt;
    if (services_.store.study_of_job(job_id) != study_id_) {
        other_jobs_.insert(job_id);
        return std::nullopt;
    }
    for (const auto& row : services_.store.study_members(study_id_))
        if (row.job_id) study_jobs_[*row.job_id] = row.index;
    if (auto it = study_jobs_.find(job_id); it != study_jobs_.end()) return it->second;
    return std::nullopt;
}

// A job-list event of one of the study's members, forwarded with its member index.
void SseStream::on_study_event(const StoredEvent& e) {
    if (ending_ || closed_) return;
    if (e.kind == "analysed") {
        enqueue(sse_frame(StoredEvent{0, 0, "member", e.data}));
        return send_study(false);
    }
    if (e.kind != "state" && e.kind != "progress") return;
    auto data = nlohmann::json::parse(e.data, nullptr, false);
    if (!data.is_object() || !data.contains("id") || !data["id"].is_number_integer()) return;
    const auto job_id = data["id"].get<std::int64_t>();
    const auto member = member_of(job_id);
    if (!member) return;
    data["job_id"] = job_id;
    data["member"] = *member;
    data["study"] = study_id_;
    data.erase("id");
    enqueue(sse_frame(StoredEvent{0, 0, "member", data.dump()}));
    if (e.kind == "state" && is_final_state(e)) send_study(false);
}

// Subscribed before the replay starts, so nothing falls between the two:
// while replaying, stored events are left to the replay (they are committed
// before they are published, so a later page holds them) and the last page
// read, on this strand, switches to live delivery.
void SseStream::on_live(const LiveEvent& live) {
    const auto& e = live.event;
    if (e.kind == "shutdown") return end("server shutting down");
    if (study_id_ != 0) return on_study_event(e);
    if (replaying_) return;
    deliver(e, live.frame, live.final_state);
}

void SseStream::replay_page() {
    auto page = topic_ != 0 ? services_.store.job_events_after(topic_, last_sent_, kReplayPage)
                            : services_.store.list_events_after(last_sent_, kReplayPage);
    if (static_cast<int>(page.size()) < kReplayPage) replaying_ = false;
    for (const auto& e : page) deliver(e);
    if (!replaying_ && finished_at_start_) end("job finished");
}

void SseStream::deliver(const StoredEvent& e, std::shared_ptr<const std::string> frame,
                        bool final_state) {
    if (ending_ || closed_) return;
    if (e.seq > 0) {
        if (e.seq <= last_sent_) return;
        last_sent_ = e.seq;
    }
    if (frame) {
        enqueue(std::move(frame));
    } else {
        enqueue(sse_frame(e));
        final_state = is_final_state(e);
    }
    if (topic_ != 0 && final_state) end("job finished");
    if (topic_ != 0 && e.kind == "deleted") end("job deleted");
}

void SseStream::end(const std::string& reason) {
    if (ending_) return;
    enqueue(sse_frame(StoredEvent{topic_, 0, "end", nlohmann::json{{"reason", reason}}.dump()}));
    ending_ = true;
}

void SseStream::enqueue(std::string frame) {
    enqueue(std::make_shared<const std::string>(std::move(frame)));
}

void SseStream::enqueue(std::shared_ptr<const std::string> frame) {
    if (closed_) return;
    if (queue_.size() >= kMaxQueuedFrames) return close();
    queue_.push_back(std::move(frame));
    if (!writing_) write_next();
}

void SseStream::write_next() {
    if (queue_.empty() && replaying_ && !ending_) replay_page();
    if (writing_) return;  // the replay's frames started a write
    if (queue_.empty()) {
        if (ending_) close();
        return;
    }
    writing_ = true;
    stream_.expires_after(services_.limits.write_timeout);
    net::async_write(stream_, net::buffer(*queue_.front()),
                     beast::bind_front_handler(&SseStream::on_write, shared_from_this()));
}

void SseStream::on_write(beast::error_code ec, std::size_t) {
    writing_ = false;
    if (ec) return close();
    stream_.expires_never();
    queue_.pop_front();
    write_next();
}

// The client sends nothing on an event stream; a read completes only when it leaves.
void SseStream::watch_peer() {
    stream_.socket().async_read_some(
        net::buffer(peer_bytes_), [self = shared_from_this()](beast::error_code ec, std::size_t) {
            if (ec) return self->close();
            self->watch_peer();
        });
}

void SseStream::arm_heartbeat() {
    if (closed_) return;
    heartbeat_.expires_after(services_.limits.heartbeat);
    heartbeat_.async_wait([self = shared_from_this()](beast::error_code ec) {
        if (ec || self->closed_) return;
        if (self->queue_.empty() && !self->ending_) self->enqueue(": heartbeat\n\n");
        self->arm_heartbeat();
    });
}

void SseStream::close() {
    if (closed_) return;
    closed_ = true;
    subscription_.reset();
    study_subscription_.reset();
    heartbeat_.cancel();
    beast::error_code ignored;
    stream_.socket().shutdown(net::ip::tcp::socket::shutdown_both, ignored);
    stream_.close();
}

}  // namespace peridyn::server
