// The out-of-process protocol, server side. A job that runs outside peridynd
// (a child process, a Slurm job) gets a folder under the store's directory,
//   <db dir>/jobs/<id>/
//     case.json       the case, written by the server
//     resume.pdckpt   the checkpoint to continue from, written by the server
//     events.jsonl    appended by `peridyn run --events`, one JSON object a line
//     body.pdbody, snapshots/*.pdsnap, checkpoint_*.pdckpt   named by its lines
//     stderr.log      the child's standard error (its last lines explain a crash)
//     summary.json, curve.csv, damage_*.vtu, damage.pvd       the CLI's own outputs
// and the server follows events.jsonl (docs/executors.md has every line's
// fields). The file is an input boundary: a line that is not what the
// protocol says fails the job with a reason naming the line and the field;
// it never throws anything but ProtocolError and the store's own errors.
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>

#include "jobs/event_hub.hpp"
#include "jobs/job_reporter.hpp"
#include "store/store.hpp"

namespace peridyn::server {

inline constexpr int kEventsProtocol = 1;
inline constexpr const char* kEventsFile = "events.jsonl";
inline constexpr const char* kResumeFile = "resume.pdckpt";
inline constexpr const char* kCaseFile = "case.json";
inline constexpr const char* kStderrFile = "stderr.log";

struct ProtocolError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// The run's last line.
struct EndEvent {
    std::string status;  // succeeded, failed, cancelled
    nlohmann::json summary;
    std::optional<std::string> error;
};

// Creates the folder (and snapshots/) and writes case.json; when the job has
// a stored checkpoint, writes it to resume.pdckpt and returns true.
bool prepare_job_folder(const std::filesystem::path& folder, const JobRecord& job, Store& store);

class EventsFollower {
public:
    EventsFollower(std::filesystem::path folder, const JobRecord& job, JobReporter& reporter,
                   Store& store, EventHub& hub);

    // Applies every complete line appended since the last call (at most
    // max_bytes of new text a call, so a flood cannot hold the worker).
    // Throws ProtocolError.
    void poll(std::size_t max_bytes = 8 << 20);
    // The writer is gone: reads the rest; a last line without its newline is
    // a truncated line (ProtocolError).
    void finish();

    bool started() const { return started_; }
    const std::optional<EndEvent>& end() const { return end_; }
    const std::optional<std::string>& host() const { return host_; }
    std::int64_t lines() const { return line_number_; }
    std::filesystem::path events_path() const { return folder_ / kEventsFile; }

private:
    void apply(const std::string& line);
    void on_start(const nlohmann::json& j);
    [[noreturn]] void fail(const std::string& what) const;
    std::vector<std::byte> read_named_file(const nlohmann::json& j, std::size_t max_bytes,
                                           bool* missing = nullptr);

    std::filesystem::path folder_;
    const JobRecord& job_;
    JobReporter& reporter_;
    Store& store_;
    EventHub& hub_;
    std::uint64_t offset_ = 0;
    std::string pending_;
    std::int64_t line_number_ = 0;
    bool started_ = false;
    std::optional<EndEvent> end_;
    std::optional<std::string> host_;
};

// The bytes of the files under folder (0 when there is none).
std::int64_t folder_bytes(const std::filesystem::path& folder);

// Retention: removes the bulky files of a finished job's folder (its
// snapshots/, checkpoints, events file, standard error, and every damage_*.vtu
// but the last), keeping the case, the summary, the curve and the final state.
// Returns the bytes removed.
std::int64_t prune_job_folder(const std::filesystem::path& folder);

// The end of a run's standard error, newlines as '|', for a failure reason a person
// can act on (the process and slurm back ends).
std::string stderr_tail(const std::filesystem::path& path, std::size_t max_bytes = 600);

}  // namespace peridyn::server
