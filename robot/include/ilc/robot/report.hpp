// The experiment's output folder: tidy CSV and JSON of every per-iteration figure, the claims
// of the paper checked against the simulation, report.md and the figures.
#pragma once

#include "ilc/robot/experiment.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace ilc::robot {

/// One claim of the paper beside what the simulation shows.
struct Claim {
  std::string section;   ///< "V-D", "II-D", ...
  std::string claim;     ///< the paper's statement, short
  std::string observed;  ///< what the simulation shows, with numbers
  std::string verdict;   ///< "agrees", "partly", "does not agree"
};

/// Evaluates the claims of Sections V-D, V-C, IV and II-D on the result.
std::vector<Claim> evaluate_claims(const ComparisonResult& result);

/// Writes iterations.csv, path.csv, models.csv, results.json and report.md into `dir`, then the
/// figures with scripts/plot_experiment.py (embedded; written to `dir` as well) when
/// /usr/bin/python3 with matplotlib is there. Returns a line on how the figures went.
std::string write_outputs(const ComparisonResult& result, const std::filesystem::path& dir);

}  // namespace ilc::robot
