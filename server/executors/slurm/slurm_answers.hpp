// What the Slurm commands answer, read as an input boundary. The slurm
// executor asks for fixed, machine-readable formats only:
//   sbatch --parsable                          "<job id>" or "<job id>;<cluster>"
//   squeue --noheader --states=all --jobs=ID --format=%i|%T|%N|%r
//   sacct --noheader --parsable2 --jobs=ID --format=JobIDRaw,State,ExitCode,NodeList
// and anything else (an empty answer where a line was due, a field that is
// not what it should be, a state this code does not know) is a SlurmAnswerError
// naming the command, the line, the field and the value. Parsing changes
// nothing: the caller decides what a bad answer does to the job.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace peridyn::server {

struct SlurmAnswerError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// Every job state Slurm 22.05 reports (squeue %T, sacct State), by its name.
enum class SlurmState {
    pending,
    configuring,
    running,
    completing,
    suspended,
    stopped,
    signaling,
    stage_out,
    resizing,
    requeued,
    requeue_hold,
    requeue_fed,
    resv_del_hold,
    completed,
    failed,
    cancelled,
    timeout,
    node_fail,
    preempted,
    out_of_memory,
    boot_fail,
    deadline,
    special_exit,
    revoked,
};

// "PENDING" -> pending, ...; sacct's "CANCELLED by 1000" is cancelled.
// Throws SlurmAnswerError naming the value for anything else.
SlurmState parse_slurm_state(std::string_view text);
// The name Slurm prints ("NODE_FAIL").
const char* slurm_state_name(SlurmState state);

// What a Slurm state means for the job in the store.
enum class SlurmPhase {
    waiting,    // in Slurm's queue (again, after a requeue): the job shows as queued
    running,    // on a node
    succeeded,  // final: the batch script exited 0
    failed,     // final: non-zero exit, time limit, out of memory, ...
    cancelled,  // final: scancel (by the server or by an operator)
    lost,       // final without a result: the node failed or the job was preempted
                // and Slurm did not requeue it; the server requeues it itself
};
SlurmPhase phase_of(SlurmState state);
// The job service's state for a phase: queued, running, succeeded, failed,
// cancelled; "queued" for lost (it goes back to the server's queue).
const char* job_state_of(SlurmPhase phase);
// A sentence for the job's error or requeue reason ("the job hit its time limit").
std::string describe(SlurmState state);

// sbatch --parsable's answer: the job id. Throws SlurmAnswerError.
std::int64_t parse_sbatch_job_id(std::string_view answer);

// One job as squeue or sacct reports it.
struct SlurmJobStatus {
    std::int64_t job_id = 0;
    SlurmState state = SlurmState::pending;
    std::string nodes;               // the node list ("" while pending)
    std::string reason;              // squeue's reason (why pending), "" from sacct
    std::optional<int> exit_code;    // sacct's ExitCode "code:signal"
    std::optional<int> exit_signal;  // sacct's
};

// squeue's answer for --jobs=job_id in the format above. nullopt when it
// lists no job (squeue forgot it: ask sacct). Throws SlurmAnswerError for a
// line that is not the format, or that is another job.
std::optional<SlurmJobStatus> parse_squeue(std::string_view answer, std::int64_t job_id);

// sacct's answer for --jobs=job_id: the job's own line (its steps, ID.batch
// and ID.extern, are skipped). nullopt when it has no line for the job.
std::optional<SlurmJobStatus> parse_sacct(std::string_view answer, std::int64_t job_id);

// The squeue --format and sacct --format arguments parse_squeue/parse_sacct read.
inline constexpr const char* kSqueueFormat = "%i|%T|%N|%r";
inline constexpr const char* kSacctFormat = "JobIDRaw,State,ExitCode,NodeList";

}  // namespace peridyn::server
