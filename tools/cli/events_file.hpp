// `peridyn run --events FILE`: the line protocol a job service follows
// (docs/executors.md). One JSON object a line, appended and flushed line by
// line; bulk data goes into files in the output folder, each written under a
// temporary name and renamed before the line that names it.
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "peridyn/run_observer.hpp"
#include "peridyn/simulation.hpp"

namespace peridyn::cli {

class EventsFile {
public:
    // Opens (appends to) path; throws std::runtime_error naming the file.
    EventsFile(const std::filesystem::path& path, const std::filesystem::path& out_dir);
    ~EventsFile();
    EventsFile(const EventsFile&) = delete;
    EventsFile& operator=(const EventsFile&) = delete;

    void start(std::int64_t particles, std::int64_t bonds, std::int64_t resumed_from_step);
    void body(const ParticleState& state);
    void progress(const Progress& p);
    void curve_point(const CurvePoint& p);
    void snapshot(const DamageSnapshot& s);
    void checkpoint(const Checkpoint& c);
    void message(const std::string& text);
    void end(const nlohmann::json& summary);

    std::int64_t last_snapshot_step() const { return last_snapshot_step_; }

private:
    void line(const nlohmann::json& j);
    std::filesystem::path out_dir_;
    std::FILE* file_ = nullptr;
    std::string previous_checkpoint_, older_checkpoint_;
    std::int64_t last_snapshot_step_ = -1;
    std::int64_t snapshots_ = 0;
};

}  // namespace peridyn::cli
