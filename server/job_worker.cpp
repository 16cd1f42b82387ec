#include "job_worker.hpp"

#include <omp.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "peridyn/case.hpp"
#include "peridyn/simulation.hpp"
#include "snapshot_codec.hpp"

namespace peridyn::server {

using nlohmann::json;

namespace {

json progress_json(const Progress& p, double steps_per_s) {
    json j = {{"step", p.step},
              {"stage_index", p.stage_index},
              {"stage", p.stage_name},
              {"stage_count", p.stage_count},
              {"fraction", p.fraction},
              {"elapsed_s", p.elapsed_s},
              {"eta_s", p.eta_s >= 0 ? json(p.eta_s) : json(nullptr)},
              {"force_N", p.force_N},
              {"displacement_m", p.displacement_m},
              {"broken_bonds", p.broken_bonds},
              {"steps_per_s", steps_per_s}};
    if (p.load_increment > 0) {
        j["load_increment"] = p.load_increment;
        j["iterations_in_increment"] = p.iterations_in_increment;
    }
    return j;
}

// Stores what the solver reports, at most every progress interval, and
// publishes each committed batch. Runs on the solver's thread.
class PersistingObserver : public RunObserver {
public:
    PersistingObserver(std::int64_t job_id, Store& store, EventHub& hub, Metrics& metrics,
                       RunningJob& running, double interval_s)
        : job_id_(job_id), store_(store), hub_(hub), metrics_(metrics), running_(running),
          interval_(interval_s) {}

    void on_body_ready(const ParticleState& state) override {
        store_.store_body(job_id_, static_cast<std::int64_t>(state.x.size()), encode_body(state));
        body_stored_ = true;
    }

    void on_progress(const Progress& p) override {
        auto now = std::chrono::steady_clock::now();
        if (p.step > last_step_) {
            metrics_.add_steps(p.step - last_step_);
            if (p.elapsed_s > 0) running_.steps_per_s = static_cast<double>(p.step) / p.elapsed_s;
            last_step_ = p.step;
        }
        latest_ = p;
        have_latest_ = true;
        if (now - last_flush_ >= interval_) flush();
    }

    void on_curve_point(const CurvePoint& point) override {
        pending_curve_.push_back(point);
        if (pending_curve_.size() >= 1000) flush();
    }

    void on_snapshot(const DamageSnapshot& snapshot) override {
        flush();
        hub_.publish(store_.store_snapshot(job_id_, snapshots_, snapshot, encode_snapshot(snapshot)));
        ++snapshots_;
        last_snapshot_step_ = snapshot.step;
    }

    void on_message(const std::string& message) override {
        hub_.publish(store_.append_message(job_id_, message));
    }

    bool cancel_requested() override { return running_.cancel || running_.interrupted; }

    // Curve points and progress first, so the store never holds a checkpoint
    // ahead of the curve it continues.
    void on_checkpoint(const Checkpoint& checkpoint) override {
        flush();
        save_checkpoint(checkpoint);
    }

    void save_checkpoint(const Checkpoint& checkpoint) {
        auto started = std::chrono::steady_clock::now();
        std::ostringstream out(std::ios::binary);
        checkpoint.write(out);
        const std::string bytes = std::move(out).str();
        store_.save_checkpoint(job_id_, checkpoint.step,
                               std::as_bytes(std::span(bytes.data(), bytes.size())));
        last_checkpoint_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
        last_checkpoint_bytes_ = static_cast<std::int64_t>(bytes.size());
    }

    // A resumed attempt continues the numbering of what it kept.
    void continue_after(std::int64_t step, std::int64_t curve_points, const ResumePoint& kept) {
        last_step_ = step;
        curve_index_ = curve_points;
        snapshots_ = kept.snapshots_kept;
        last_snapshot_step_ = kept.last_snapshot_step;
    }

    // Whatever is still buffered, stored now.
    void flush() {
        std::string progress;
        if (have_latest_) {
            progress = progress_json(latest_, running_.steps_per_s).dump();
            have_latest_ = false;
        }
        if (progress.empty() && pending_curve_.empty()) return;
        auto events = store_.record_progress(job_id_, progress, pending_curve_, curve_index_);
        curve_index_ += static_cast<std::int64_t>(pending_curve_.size());
        pending_curve_.clear();
        last_flush_ = std::chrono::steady_clock::now();
        hub_.publish(events);
        if (!progress.empty()) {
            // The job list carries progress too, live only (not replayed).
            json brief = {{"id", job_id_}, {"state", "running"}, {"fraction", latest_.fraction},
                          {"step", latest_.step}, {"broken_bonds", latest_.broken_bonds}};
            hub_.publish(StoredEvent{0, 0, "progress", brief.dump()});
        }
    }

    bool body_stored() const { return body_stored_; }
    double last_checkpoint_s() const { return last_checkpoint_s_; }
    std::int64_t last_checkpoint_bytes() const { return last_checkpoint_bytes_; }
    std::int64_t snapshots() const { return snapshots_; }
    std::int64_t last_snapshot_step() const { return last_snapshot_step_; }

private:
    std::int64_t job_id_;
    Store& store_;
    EventHub& hub_;
    Metrics& metrics_;
    RunningJob& running_;
    std::chrono::duration<double> interval_;
    std::chrono::steady_clock::time_point last_flush_{};
    Progress latest_;
    bool have_latest_ = false;
    std::vector<CurvePoint> pending_curve_;
    std::int64_t curve_index_ = 0;
    std::int64_t last_step_ = 0;
    std::int64_t snapshots_ = 0;
    std::int64_t last_snapshot_step_ = -1;
    bool body_stored_ = false;
    double last_checkpoint_s_ = -1;  // < 0: none taken by this attempt
    std::int64_t last_checkpoint_bytes_ = 0;
};

// A final checkpoint at shutdown is worth taking when it is quick: judged by
// the last one this attempt wrote, else by the size of the state.
bool final_checkpoint_is_quick(const PersistingObserver& observer, const Simulation& simulation) {
    if (observer.last_checkpoint_s() >= 0) return observer.last_checkpoint_s() < 2.0;
    const std::int64_t bytes = 48 * simulation.particle_count() + 4 * simulation.bond_count();
    return bytes < 256LL * 1024 * 1024;
}

// A re-queued job with a checkpoint continues from it; a checkpoint that
// cannot be read or does not fit the case is dropped with the results it
// belongs to, and the job runs from the start.
std::unique_ptr<Simulation> start_simulation(const JobRecord& job, const Case& c, const RunOptions& options,
                                             Store& store, EventHub& hub, PersistingObserver& observer) {
    if (!job.checkpoint_step) return std::make_unique<Simulation>(c, options);
    auto stored = store.checkpoint(job.id);
    if (!stored) return std::make_unique<Simulation>(c, options);
    std::unique_ptr<Simulation> resumed;
    Checkpoint checkpoint;
    std::string why;
    try {
        std::istringstream in(std::string(reinterpret_cast<const char*>(stored->blob.data()), stored->blob.size()),
                              std::ios::binary);
        checkpoint = Checkpoint::read(in);
        resumed = std::make_unique<Simulation>(c, options, checkpoint);
    } catch (const std::exception& e) {  // std::runtime_error: a bad file; std::invalid_argument: another body
        why = e.what();
    }
    if (!resumed) {
        std::cerr << "peridynd: job " << job.id << ": checkpoint at step " << stored->step
                  << " unusable, running from the start: " << why << std::endl;
        hub.publish(store.discard_checkpoint(job.id, why));
        return std::make_unique<Simulation>(c, options);
    }
    auto kept = store.resume_from_checkpoint(job.id, checkpoint.step, checkpoint.curve);
    hub.publish(kept.events);
    observer.continue_after(checkpoint.step, static_cast<std::int64_t>(checkpoint.curve.size()), kept);
    std::cerr << "peridynd: job " << job.id << ": resumed from the checkpoint at step " << checkpoint.step << " ("
              << checkpoint.curve.size() << " curve points, " << kept.snapshots_kept << " snapshots kept)"
              << std::endl;
    return resumed;
}

DamageSnapshot snapshot_of(const ParticleState& state, std::int64_t step, int stage_index) {
    DamageSnapshot s;
    s.step = step;
    s.stage_index = stage_index;
    std::size_t n = state.x.size();
    s.damage.resize(n);
    s.displacement.resize(3 * n);
    for (std::size_t i = 0; i < n; ++i) {
        s.damage[i] = i < state.damage.size() ? static_cast<float>(state.damage[i]) : 0.0f;
        s.displacement[3 * i] = i < state.ux.size() ? static_cast<float>(state.ux[i]) : 0.0f;
        s.displacement[3 * i + 1] = i < state.uy.size() ? static_cast<float>(state.uy[i]) : 0.0f;
        s.displacement[3 * i + 2] = i < state.uz.size() ? static_cast<float>(state.uz[i]) : 0.0f;
    }
    return s;
}

const char* state_name(RunSummary::Status status) {
    switch (status) {
        case RunSummary::Status::succeeded: return "succeeded";
        case RunSummary::Status::cancelled: return "cancelled";
        case RunSummary::Status::failed: return "failed";
    }
    return "failed";
}

}  // namespace

int solver_threads(const ServerConfig& config) {
    return config.threads_per_job > 0 ? config.threads_per_job : std::max(1, omp_get_max_threads());
}

JobWorkers::JobWorkers(const ServerConfig& config, Store& store, EventHub& hub, JobQueue& queue,
                       Metrics& metrics)
    : config_(config), store_(store), hub_(hub), queue_(queue), metrics_(metrics) {}

JobWorkers::~JobWorkers() { join(); }

void JobWorkers::start() {
    for (int i = 0; i < std::max(1, config_.workers); ++i) threads_.emplace_back([this] { work(); });
}

void JobWorkers::join() {
    for (auto& t : threads_) {
        if (t.joinable()) t.join();
    }
    threads_.clear();
}

void JobWorkers::work() {
    while (auto claimed = queue_.next()) {
        auto& [job, running] = *claimed;
        try {
            run_job(job, *running);
        } catch (const std::exception& e) {
            // The store itself failed; leave the job for the next start-up to re-queue.
            std::cerr << "peridynd: job " << job.id << ": " << e.what() << std::endl;
        }
        queue_.finished(job.id);
    }
}

void JobWorkers::run_job(const JobRecord& job, RunningJob& running) {
    std::cerr << "peridynd: job " << job.id << " (" << job.case_name << ") attempt " << job.attempt
              << " started, " << job.threads.value_or(solver_threads(config_)) << " solver thread(s)" << std::endl;
    std::string state = "failed";
    std::optional<std::string> summary_json, error;
    PersistingObserver observer(job.id, store_, hub_, metrics_, running, config_.progress_interval_s);
    try {
        auto loaded = load_case(json::parse(job.document), CaseLimits{config_.max_particles});
        if (!loaded.ok()) {
            std::string message = "the case no longer validates:";
            for (const auto& e : loaded.errors) {
                message += ' ';
                message += e.to_string();
                message += ';';
            }
            throw std::runtime_error(message);
        }
        RunOptions options{job.threads.value_or(solver_threads(config_)), config_.progress_interval_s};
        options.checkpoint_interval_s = config_.checkpoint_interval_s;
        auto simulation_ptr = start_simulation(job, *loaded.value, options, store_, hub_, observer);
        Simulation& simulation = *simulation_ptr;
        RunSummary summary = simulation.run(observer);
        observer.flush();
        if (summary.status == RunSummary::Status::cancelled && running.interrupted && !running.cancel &&
            config_.checkpoint_interval_s > 0 && final_checkpoint_is_quick(observer, simulation)) {
            // Stopped at a step boundary by the shutdown: the next start continues from here.
            try {
                observer.save_checkpoint(simulation.checkpoint());
                std::cerr << "peridynd: job " << job.id << ": final checkpoint at step " << summary.steps << " ("
                          << observer.last_checkpoint_bytes() << " bytes)" << std::endl;
            } catch (const std::exception& e) {
                std::cerr << "peridynd: job " << job.id << ": no final checkpoint: " << e.what() << std::endl;
            }
        }
        if (summary.status != RunSummary::Status::cancelled || !running.interrupted) {
            // Keep the final state as a snapshot unless the solver just sent it.
            if (observer.last_snapshot_step() != summary.steps) {
                auto final_state = simulation.state();
                if (!final_state.x.empty()) {
                    if (!observer.body_stored()) observer.on_body_ready(final_state);
                    int last_stage = static_cast<int>(loaded.value->stages.size()) - 1;
                    auto s = snapshot_of(final_state, summary.steps, std::max(0, last_stage));
                    if (!simulation.curve().empty()) s.time_s = simulation.curve().back().time_s;
                    observer.on_snapshot(s);
                }
            }
        }
        state = state_name(summary.status);
        summary_json = summary.to_json().dump();
        if (summary.status == RunSummary::Status::failed) error = summary.error;
    } catch (const std::exception& e) {
        observer.flush();
        state = "failed";
        error = e.what();
    }
    if (running.interrupted && state == "cancelled" && !running.cancel) {
        hub_.publish(store_.requeue(job.id, "server shutting down; the job will run again"));
        std::cerr << "peridynd: job " << job.id << " interrupted by shutdown, re-queued" << std::endl;
        return;
    }
    hub_.publish(store_.finish_job(job.id, state, summary_json, error));
    metrics_.job_finished(state);
    std::cerr << "peridynd: job " << job.id << " " << state << (error ? ": " + *error : "")
              << std::endl;
}

}  // namespace peridyn::server
