#include "executors/slurm/slurm_answers.hpp"

#include <array>
#include <charconv>
#include <utility>
#include <vector>

namespace peridyn::server {

namespace {

constexpr std::array<std::pair<SlurmState, const char*>, 24> kStateNames{{
    {SlurmState::pending, "PENDING"},
    {SlurmState::configuring, "CONFIGURING"},
    {SlurmState::running, "RUNNING"},
    {SlurmState::completing, "COMPLETING"},
    {SlurmState::suspended, "SUSPENDED"},
    {SlurmState::stopped, "STOPPED"},
    {SlurmState::signaling, "SIGNALING"},
    {SlurmState::stage_out, "STAGE_OUT"},
    {SlurmState::resizing, "RESIZING"},
    {SlurmState::requeued, "REQUEUED"},
    {SlurmState::requeue_hold, "REQUEUE_HOLD"},
    {SlurmState::requeue_fed, "REQUEUE_FED"},
    {SlurmState::resv_del_hold, "RESV_DEL_HOLD"},
    {SlurmState::completed, "COMPLETED"},
    {SlurmState::failed, "FAILED"},
    {SlurmState::cancelled, "CANCELLED"},
    {SlurmState::timeout, "TIMEOUT"},
    {SlurmState::node_fail, "NODE_FAIL"},
    {SlurmState::preempted, "PREEMPTED"},
    {SlurmState::out_of_memory, "OUT_OF_MEMORY"},
    {SlurmState::boot_fail, "BOOT_FAIL"},
    {SlurmState::deadline, "DEADLINE"},
    {SlurmState::special_exit, "SPECIAL_EXIT"},
    {SlurmState::revoked, "REVOKED"},
}};

// A value quoted for an error message, cut to a readable length, control
// characters shown as '?'.
std::string quoted(std::string_view v) {
    std::string out = "'";
    for (std::size_t i = 0; i < v.size() && i < 80; ++i) {
        unsigned char c = static_cast<unsigned char>(v[i]);
        out += (c < 0x20 || c == 0x7f) ? '?' : static_cast<char>(c);
    }
    if (v.size() > 80) out += "...";
    return out + "'";
}

std::string_view trim(std::string_view s) {
    while (!s.empty() &&
           (s.front() == ' ' || s.front() == '\t' || s.front() == '\r' || s.front() == '\n'))
        s.remove_prefix(1);
    while (!s.empty() &&
           (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '\n'))
        s.remove_suffix(1);
    return s;
}

std::vector<std::string_view> split(std::string_view s, char sep) {
    std::vector<std::string_view> parts;
    std::size_t start = 0;
    for (;;) {
        std::size_t at = s.find(sep, start);
        if (at == std::string_view::npos) {
            parts.push_back(s.substr(start));
            return parts;
        }
        parts.push_back(s.substr(start, at - start));
        start = at + 1;
    }
}

// The non-empty lines of an answer.
std::vector<std::string_view> lines_of(std::string_view answer) {
    std::vector<std::string_view> lines;
    for (auto line : split(answer, '\n')) {
        line = trim(line);
        if (!line.empty()) lines.push_back(line);
    }
    return lines;
}

// A positive decimal job id, all of text; nullopt otherwise.
std::optional<std::int64_t> job_id_of(std::string_view text) {
    std::int64_t id = 0;
    auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), id);
    if (ec != std::errc() || end != text.data() + text.size() || id <= 0 || text.front() == '+')
        return std::nullopt;
    return id;
}

std::optional<int> int_of(std::string_view text) {
    int v = 0;
    auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc() || end != text.data() + text.size() || text.empty()) return std::nullopt;
    return v;
}

std::string fields_text(std::size_t n) {
    return std::to_string(n) + (n == 1 ? " field" : " fields");
}

[[noreturn]] void bad(const std::string& where, const std::string& what) {
    throw SlurmAnswerError(where + ": " + what);
}

}  // namespace

SlurmState parse_slurm_state(std::string_view text) {
    std::string_view name = trim(text);
    // sacct: "CANCELLED by 1000" (the uid that cancelled).
    if (auto by = name.find(" by "); by != std::string_view::npos) {
        auto uid = name.substr(by + 4);
        if (!int_of(uid) || name.substr(0, by) != "CANCELLED")
            throw SlurmAnswerError("state " + quoted(text) + " is not a Slurm job state");
        name = name.substr(0, by);
    }
    for (const auto& [state, n] : kStateNames)
        if (name == n) return state;
    throw SlurmAnswerError("state " + quoted(text) + " is not a Slurm job state");
}

const char* slurm_state_name(SlurmState state) {
    for (const auto& [s, n] : kStateNames)
        if (s == state) return n;
    return "UNKNOWN";
}

SlurmPhase phase_of(SlurmState state) {
    switch (state) {
        case SlurmState::pending:
        case SlurmState::configuring:
        case SlurmState::suspended:
        case SlurmState::stopped:
        case SlurmState::requeued:
        case SlurmState::requeue_hold:
        case SlurmState::requeue_fed:
        case SlurmState::resv_del_hold:
            return SlurmPhase::waiting;
        case SlurmState::running:
        case SlurmState::completing:
        case SlurmState::signaling:
        case SlurmState::stage_out:
        case SlurmState::resizing:
            return SlurmPhase::running;
        case SlurmState::completed:
            return SlurmPhase::succeeded;
        case SlurmState::cancelled:
        case SlurmState::revoked:
            return SlurmPhase::cancelled;
        case SlurmState::node_fail:
        case SlurmState::preempted:
            return SlurmPhase::lost;
        case SlurmState::failed:
        case SlurmState::timeout:
        case SlurmState::out_of_memory:
        case SlurmState::boot_fail:
        case SlurmState::deadline:
        case SlurmState::special_exit:
            return SlurmPhase::failed;
    }
    return SlurmPhase::failed;
}

const char* job_state_of(SlurmPhase phase) {
    switch (phase) {
        case SlurmPhase::waiting:
        case SlurmPhase::lost:
            return "queued";
        case SlurmPhase::running:
            return "running";
        case SlurmPhase::succeeded:
            return "succeeded";
        case SlurmPhase::failed:
            return "failed";
        case SlurmPhase::cancelled:
            return "cancelled";
    }
    return "failed";
}

std::string describe(SlurmState state) {
    switch (state) {
        case SlurmState::timeout:
            return "the Slurm job hit its time limit (TIMEOUT)";
        case SlurmState::out_of_memory:
            return "the Slurm job ran out of memory (OUT_OF_MEMORY)";
        case SlurmState::node_fail:
            return "the Slurm job's node failed (NODE_FAIL)";
        case SlurmState::preempted:
            return "the Slurm job was preempted (PREEMPTED)";
        case SlurmState::boot_fail:
            return "the Slurm job's node did not boot (BOOT_FAIL)";
        case SlurmState::deadline:
            return "the Slurm job passed its deadline (DEADLINE)";
        case SlurmState::cancelled:
            return "the Slurm job was cancelled (CANCELLED)";
        case SlurmState::failed:
            return "the Slurm job's batch script failed (FAILED)";
        default:
            return std::string("the Slurm job is ") + slurm_state_name(state);
    }
}

std::int64_t parse_sbatch_job_id(std::string_view answer) {
    auto lines = lines_of(answer);
    if (lines.empty()) bad("sbatch --parsable", "empty answer; expected a job id");
    if (lines.size() > 1)
        bad("sbatch --parsable", std::to_string(lines.size()) + " lines (" + quoted(answer) +
                                     "); expected one line with the job id");
    auto fields = split(lines[0], ';');  // "<id>;<cluster>" on a multi-cluster set-up
    if (fields.size() > 2)
        bad("sbatch --parsable", "answer " + quoted(lines[0]) + " is not '<job id>[;<cluster>]'");
    auto id = job_id_of(fields[0]);
    if (!id) bad("sbatch --parsable", "job id " + quoted(fields[0]) + " is not a positive integer");
    return *id;
}

std::optional<SlurmJobStatus> parse_squeue(std::string_view answer, std::int64_t job_id) {
    auto lines = lines_of(answer);
    if (lines.empty()) return std::nullopt;
    if (lines.size() > 1)
        bad("squeue", std::to_string(lines.size()) + " lines for job " + std::to_string(job_id) +
                          "; expected one");
    const std::string where = "squeue line 1";
    auto fields = split(lines[0], '|');
    if (fields.size() < 4)
        bad(where, quoted(lines[0]) + " has " + fields_text(fields.size()) + "; expected 4 (" +
                       kSqueueFormat + ")");
    SlurmJobStatus status;
    auto id = job_id_of(fields[0]);
    if (!id) bad(where, "field 1 (job id) " + quoted(fields[0]) + " is not a positive integer");
    if (*id != job_id)
        bad(where, "field 1 (job id) is " + std::to_string(*id) + ", not the job asked for (" +
                       std::to_string(job_id) + ")");
    status.job_id = *id;
    try {
        status.state = parse_slurm_state(fields[1]);
    } catch (const SlurmAnswerError& e) {
        bad(where, std::string("field 2 (") + e.what() + ")");
    }
    status.nodes = std::string(trim(fields[2]));
    // The reason is last: whatever follows the third '|'.
    std::string_view rest = lines[0];
    for (int i = 0; i < 3; ++i) rest.remove_prefix(rest.find('|') + 1);
    status.reason = std::string(trim(rest));
    return status;
}

std::optional<SlurmJobStatus> parse_sacct(std::string_view answer, std::int64_t job_id) {
    auto lines = lines_of(answer);
    std::optional<SlurmJobStatus> found;
    int n = 0;
    for (auto line : lines) {
        ++n;
        const std::string where = "sacct line " + std::to_string(n);
        auto fields = split(line, '|');
        if (fields.size() != 4)
            bad(where, quoted(line) + " has " + std::to_string(fields.size()) +
                           " fields; expected 4 (" + kSacctFormat + ")");
        // Steps ("123.batch", "123.extern", "123.0") belong to the job; skip them.
        auto id_text = fields[0];
        auto dot = id_text.find('.');
        auto id = job_id_of(id_text.substr(0, dot));
        if (!id) bad(where, "field 1 (JobIDRaw) " + quoted(id_text) + " is not a job id");
        if (*id != job_id)
            bad(where, "field 1 (JobIDRaw) is job " + std::to_string(*id) +
                           ", not the job asked for (" + std::to_string(job_id) + ")");
        if (dot != std::string_view::npos) continue;
        if (found) bad(where, "a second line for job " + std::to_string(job_id));
        SlurmJobStatus status;
        status.job_id = *id;
        try {
            status.state = parse_slurm_state(fields[1]);
        } catch (const SlurmAnswerError& e) {
            bad(where, std::string("field 2 (") + e.what() + ")");
        }
        auto exit = split(fields[2], ':');
        auto code = exit.size() == 2 ? int_of(exit[0]) : std::nullopt;
        auto signal = exit.size() == 2 ? int_of(exit[1]) : std::nullopt;
        if (!code || !signal)
            bad(where, "field 3 (ExitCode) " + quoted(fields[2]) + " is not '<code>:<signal>'");
        status.exit_code = code;
        status.exit_signal = signal;
        status.nodes = std::string(trim(fields[3]));
        if (status.nodes == "None assigned") status.nodes.clear();
        found = status;
    }
    return found;
}

}  // namespace peridyn::server
