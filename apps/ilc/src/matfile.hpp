// Signal files in MATLAB's MAT format (v5, and v7.3 where libmatio was built with HDF5, as
// Debian's is), read and written through libmatio.
//
// A MAT signal file holds one real double vector of n samples (n x 1 or 1 x n) per axis, named
// by the axis; other variables (a `time` vector, a logger's bookkeeping) are ignored. A file
// without them may instead hold one real double n x axes matrix named `signals`, whose columns
// are the axes in the job's order. Anything else is an InputError of one line naming the file,
// the variable and what was expected. Written files are MAT v5 (readable by MATLAB, Octave and
// scipy.io.loadmat), one variable per axis (and `time` when a sample time is given).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "signals.hpp"

namespace ilc::app {

/// The columns of a MAT file in the order of `axes`, each of n samples. With all_required, every
/// axis must be present; otherwise absent ones come back empty. Non-finite samples are refused.
/// @throws InputError "<path>: <what was wrong>, expected <what>".
std::vector<Eigen::VectorXd> read_mat(const std::filesystem::path& path,
                                      const std::vector<std::string>& axes, Eigen::Index n,
                                      bool all_required = true);

/// Every real double vector variable of a MAT file (a `time` vector aside), by name, all of one
/// length (identification, noise estimation).
/// @throws InputError as read_mat, and when the vectors differ in length or there is none.
NamedSignals read_mat_named(const std::filesystem::path& path);

/// The MAT v5 bytes of the given columns (all of one length), one variable per axis. Axis names
/// must be MATLAB identifiers (a letter, then letters, digits or '_', at most 63).
/// @throws InputError naming an axis that cannot be a variable name; Failure when libmatio fails.
std::string format_mat(const std::vector<std::string>& axes,
                       const std::vector<Eigen::VectorXd>& columns,
                       std::optional<double> sample_time = std::nullopt);
std::string format_mat(const std::vector<std::string>& axes, const ColumnRefs& columns,
                       std::optional<double> sample_time = std::nullopt);

}  // namespace ilc::app
