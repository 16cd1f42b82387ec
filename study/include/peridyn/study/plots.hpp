// The study's figures, the same wherever the study ran: a gnuplot script (plots.gp)
// over the files of an output folder (the members' curves, the mixed-mode sweep's
// table, the damage maps) and, when gnuplot is on PATH, the PNGs it draws there.
// The report links them by name (mode1-mixed.png, tear-x.png, ...).
//
//   peridyn reproduce: the local runner has written the curves and damage maps, then
//     write_figures(analysis, out, FigureInputs::present);
//   the server: a folder of its own per study,
//     write_figures(analysis, dir, FigureInputs::write);
#pragma once

#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include "peridyn/simulation.hpp"
#include "peridyn/study/study.hpp"

namespace peridyn::study {

// A study case's damage map: the final damage of its middle layer (z closest to 0),
// "x_mm y_mm damage" rows, kept as <damage_base>.xyd beside its .vtu.
void write_damage_map(std::ostream& out, const ParticleState& final_state);

// The gnuplot script of the study's figures, from the files in `dir`: a curve's
// series is drawn where its CSV is there, a damage map where its .xyd is.
std::string plot_script(const Analysis& a, const std::filesystem::path& dir);

// What the figures read: already in the folder (a local run wrote it), or to be
// written first from the analysis (the finished study cases' curves and every table).
enum class FigureInputs { present, write };

struct Figures {
    std::vector<std::string> images;  // the PNGs the script draws, relative to the folder
    bool drawn = false;               // gnuplot ran and succeeded
    std::string problem;              // why not: no gnuplot on PATH, or where its errors are
};

// Writes plots.gp into `dir` (after the inputs, if asked) and runs gnuplot there when
// it is on PATH (its messages in gnuplot.log). Throws std::runtime_error naming the
// file it cannot write.
Figures write_figures(const Analysis& a, const std::filesystem::path& dir, FigureInputs inputs);

}  // namespace peridyn::study
