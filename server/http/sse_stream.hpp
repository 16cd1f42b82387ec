// A Server-Sent Events response: replays the stored log after Last-Event-ID
// page by page, then forwards live events as they are published, with a
// heartbeat comment while quiet. A job's stream ends after the job's final
// state; the job-list stream runs until the client or the server goes away. A
// study's stream sends the study first, then its members' state changes and
// progress, and ends when every member has finished. Everything happens on the
// connection's strand, one write at a time from one outgoing queue.
#pragma once

#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include "http/http_services.hpp"
#include "http/router.hpp"

namespace peridyn::server {

class SseStream : public std::enable_shared_from_this<SseStream> {
public:
    SseStream(boost::beast::tcp_stream&& stream, HttpServices& services,
              EventStreamRequest request);
    ~SseStream();
    void start();

private:
    void on_live(const LiveEvent& event);
    void on_study_event(const StoredEvent& event);
    // The member index of a job of this study, refreshing the links when the job is new.
    std::optional<std::int64_t> member_of(std::int64_t job_id);
    void send_study(bool full);
    // A stored event (replayed) or a live one, with its frame built once for every stream.
    void deliver(const StoredEvent& event, std::shared_ptr<const std::string> frame = nullptr,
                 bool final_state = false);
    // The next page of the stored log, read when the queue has drained, so a
    // long log never sits in memory at once.
    void replay_page();
    void enqueue(std::string frame);
    void enqueue(std::shared_ptr<const std::string> frame);
    void write_next();
    void on_write(boost::beast::error_code ec, std::size_t bytes);
    void watch_peer();
    void arm_heartbeat();
    void end(const std::string& reason);
    void close();

    boost::beast::tcp_stream stream_;
    HttpServices& services_;
    std::int64_t topic_;
    std::int64_t last_sent_;
    std::int64_t study_id_;
    std::map<std::int64_t, std::int64_t> study_jobs_;  // job id -> member index
    std::set<std::int64_t> other_jobs_;                // jobs of no concern to this study
    boost::asio::steady_timer heartbeat_;
    std::deque<std::shared_ptr<const std::string>> queue_;
    std::array<char, 512> peer_bytes_{};
    bool writing_ = false;
    bool replaying_ = true;
    bool finished_at_start_ = false;
    bool ending_ = false;
    bool closed_ = false;
    std::unique_ptr<EventStreamSource::Subscription> subscription_;
    std::unique_ptr<EventStreamSource::Subscription>
        study_subscription_;  // the study's own notices
};

}  // namespace peridyn::server
