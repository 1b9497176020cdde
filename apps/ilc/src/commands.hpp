// The commands of the ilc tool. Each returns the exit status; InputError (exit 2) and Failure
// (exit 1) propagate to main, which prints them as one line on stderr.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>

namespace ilc::app {

struct InitOptions {
  std::filesystem::path job;
  std::filesystem::path store;
  std::filesystem::path out;
};

struct UpdateOptions {
  std::filesystem::path store;
  std::filesystem::path measured;
  std::filesystem::path out;
  std::optional<std::filesystem::path> applied;
  bool force = false;   ///< record even when the measured data equal the last trial's
  bool strict = false;  ///< refuse instead of clipping at u_max / du_max
};

struct HistoryOptions {
  std::filesystem::path store;
  bool json = false;
};

struct ExportOptions {
  std::filesystem::path store;
  long iteration = 0;
  std::filesystem::path dir;
};

struct RollbackOptions {
  std::filesystem::path store;
  long to = 0;  ///< -1: back to u_0
  std::optional<std::filesystem::path> out;
};

struct DesignOptions {
  double r_n = 0.0;
  std::optional<double> r_delta_d;
  std::optional<double> kappa_inf;
  bool json = false;
};

struct ExperimentCommandOptions {
  std::filesystem::path out_dir = "results/irb1400";
  std::filesystem::path robot_model;
  int iterations = 15;
  std::uint64_t seed = 1;
  bool paper_models = false;
};

int run_init(const InitOptions& o, std::ostream& out, std::ostream& err);
int run_update(const UpdateOptions& o, std::ostream& out, std::ostream& err);
int run_history(const HistoryOptions& o, std::ostream& out, std::ostream& err);
int run_export(const ExportOptions& o, std::ostream& out, std::ostream& err);
int run_rollback(const RollbackOptions& o, std::ostream& out, std::ostream& err);
int run_design(const DesignOptions& o, std::ostream& out, std::ostream& err);
/// Only when built with the robot experiment (ILC_HAVE_ROBOT); otherwise reports that.
int run_experiment(const ExperimentCommandOptions& o, std::ostream& out, std::ostream& err);
bool have_experiment();

}  // namespace ilc::app
