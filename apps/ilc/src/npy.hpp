// Signal files in numpy's .npy format (format versions 1.0, 2.0 and 3.0 of numpy's
// "NEP 1 — A simple file format for NumPy arrays"), read and written without numpy.
//
// Two layouts are read, both little-endian float64:
//   - a structured array of shape (n,) with one '<f8' field per axis name (any order, each at
//     most once; a field named `time` is ignored), as np.save writes a record array;
//   - a plain array of shape (n, axes) (or (n,) for one axis) whose columns are the axes in the
//     job's order, C or Fortran order.
// Anything else (another dtype or byte order, a wrong shape or field name, a header that is not
// the dictionary numpy writes, a truncated or over-long file) is an InputError of one line
// naming the file and what was expected. Written files are structured arrays with the axis
// names as fields (and a leading `time` field when a sample time is given), so that they
// carry their names like the CSV header.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "signals.hpp"

namespace ilc::app {

/// The columns of an .npy file's bytes in the order of `axes`, each of n samples. With
/// all_required, every axis must be present; otherwise absent ones come back empty (a plain
/// array always holds every axis). Non-finite samples are refused, as in CSV.
/// @throws InputError "<source>: <what was wrong>, expected <what>".
std::vector<Eigen::VectorXd> parse_npy(std::string_view bytes, const std::string& source,
                                       const std::vector<std::string>& axes, Eigen::Index n,
                                       bool all_required = true);

/// Every field of a structured .npy array (a `time` field aside) with its name, n taken from the
/// shape. A plain array carries no names and is refused.
/// @throws InputError as parse_npy.
NamedSignals parse_npy_named(std::string_view bytes, const std::string& source);

/// The most bytes an .npy signal file for these axes may have (a header of at most 64 KiB plus
/// n rows of the axes and a time field). Reading stops there.
std::size_t npy_file_bound(const std::vector<std::string>& axes, Eigen::Index n);

/// The .npy bytes of the given columns (all of one length) as a structured array, fields named
/// by the axes (a first `time` field t * sample_time when given). Reading them back gives the
/// same doubles bit for bit.
std::string format_npy(const std::vector<std::string>& axes,
                       const std::vector<Eigen::VectorXd>& columns,
                       std::optional<double> sample_time = std::nullopt);
std::string format_npy(const std::vector<std::string>& axes, const ColumnRefs& columns,
                       std::optional<double> sample_time = std::nullopt);
/// The same bytes given to `sink` in pieces (the header, then blocks of rows from one reused
/// buffer), for a writer that streams them into a file.
void stream_npy(const std::vector<std::string>& axes, const ColumnRefs& columns,
                std::optional<double> sample_time,
                const std::function<void(std::string_view)>& sink);

}  // namespace ilc::app
