// The experiment's output folder: tidy CSV and JSON of every per-iteration figure, the claims
// of the paper checked against the simulation for every design run (claims.hpp), report.md and
// the figures. Every number the report states about the design, the plant and the
// identification is read from the result it reports.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "ilc/robot/claims.hpp"
#include "ilc/robot/experiment.hpp"

namespace ilc::robot {

/// Writes iterations.csv, path.csv, models.csv, designs.csv, results.json and report.md into
/// `dir`, and plot_experiment.py (embedded). Unless result.options.plots is false, draws the
/// figures with it, using the Python interpreter CMake found to import matplotlib and numpy.
/// Returns a line on how the figures went.
std::string write_outputs(const ComparisonResult& result, const std::filesystem::path& dir);

/// The Python interpreter the figures are drawn with (chosen at configure time; empty when
/// none with matplotlib and numpy was found).
std::string plotting_python();

}  // namespace ilc::robot
