// Studies on the service: a study's plan (from peridyn/study) turned into
// ordinary jobs, the members whose case waits for another member's result
// queued once it is there, and the analysis over whatever has finished.
// Knows nothing of the physics: the study library plans and analyses, the
// core loads cases.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "config.hpp"
#include "jobs/event_hub.hpp"
#include "jobs/job_queue.hpp"
#include "peridyn/study/study.hpp"
#include "http/problem.hpp"
#include "store/store.hpp"

namespace peridyn::server {

class StudyService {
public:
    StudyService(const ServerConfig& config, Store& store, EventHub& hub, JobQueue& queue);
    ~StudyService();

    // Follows job state changes and advances the studies they belong to; first
    // catches up with every study left unfinished by an earlier process.
    void start();
    void stop();

    // A request body checked and planned; throws ProblemError (422 naming the
    // member and the JSON path) when any member's case is invalid.
    struct Planned {
        std::string kind;
        nlohmann::json request;  // as stored: what the plan is rebuilt from
        std::shared_ptr<const study::Plan> plan;
    };
    Planned plan_request(const nlohmann::json& body);
    // Stores the study and queues the jobs of its members, in one transaction.
    StudyRecord submit(const User& owner, const Planned& planned);

    std::shared_ptr<const study::Plan> plan(const StudyRecord& study);
    // The members, their jobs' states and progress, and the study's state.
    nlohmann::json status_json(const StudyRecord& study);
    // The analysis of the members finished so far.
    std::shared_ptr<const study::Analysis> analysis(const StudyRecord& study);
    // Tells the service a study changed (a member finished, the study was cancelled).
    void touch(std::int64_t study_id);

private:
    void work();
    void advance(std::int64_t study_id);
    std::optional<study::MemberResult> result_of(const study::Member& m, std::int64_t job_id,
                                                 const std::optional<std::string>& observables);
    NewJob job_for(const StudyRecord& study, const study::Member& m,
                   const nlohmann::json& document);

    const ServerConfig& config_;
    Store& store_;
    EventHub& hub_;
    JobQueue& queue_;
    const std::string cases_dir_;
    std::unique_ptr<EventHub::Subscription> subscription_;

    std::mutex mutex_;
    std::map<std::int64_t, std::shared_ptr<const study::Plan>> plans_;  // by study id
    std::map<std::int64_t, study::MemberResult> results_;               // by job id, succeeded
    std::condition_variable wake_;
    std::deque<std::int64_t> todo_;  // job ids whose state changed, or -study ids
    bool stopping_ = false;
    std::thread thread_;
};

// A study's state from its members': "queued", "running", "succeeded", "failed", "cancelled".
std::string study_state(const StudyRecord& study, const nlohmann::json& members);

}  // namespace peridyn::server
