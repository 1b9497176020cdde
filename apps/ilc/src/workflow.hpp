// The design workflow commands: from a new machine to a checked design.
//   ilc excite    an input for the identification trial
//   ilc identify  ARX models (and their error over frequency) from the trial's input and output
//   ilc noise     r_n from repeated trials with the same input
//   ilc check     the design of a job file on its model and on "true" plants
//   ilc design    JOB.yaml: the per-axis design summary (the flag form stays in commands.cpp)
//   ilc plot      figures of the learning recorded in a store
// The mathematics lives in the library (ilc/identification.hpp, ilc/analysis.hpp,
// ilc/excitation.hpp, ilc/noise.hpp); here are files, options and formatting.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <iosfwd>
#include <optional>

namespace ilc::app {

/// Runs the workflow command that was parsed; nullopt when none of them was.
using WorkflowDispatch = std::function<std::optional<int>(std::ostream& out, std::ostream& err)>;

/// Registers excite, identify, noise, check and plot on app, and the job-file form of the
/// existing `design` subcommand (a positional JOB.yaml; --r-n is then not needed). Call after
/// `design` is registered and before parsing; call the result after parsing, before the other
/// commands are dispatched.
WorkflowDispatch add_workflow_commands(CLI::App& app);

}  // namespace ilc::app
