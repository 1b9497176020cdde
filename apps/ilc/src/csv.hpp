// Signal files: CSV with a header line naming the axes, then n rows of numbers. A leading
// `time` column is allowed and ignored on reading.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ilc::app {

/// How a signal file is stored, chosen by its extension (case-insensitive): `.npy` (npy.hpp),
/// `.mat` (matfile.hpp), anything else CSV. read_signals and write_signals follow it.
enum class SignalFormat { csv, npy, mat };
SignalFormat signal_format(const std::filesystem::path& path);

/// Parses CSV text holding one column per axis (any order, each at most once, an optional
/// leading `time` column) and exactly n data rows. Returns the columns in the order of `axes`.
/// With all_required, every axis must have its column; otherwise absent columns come back as
/// empty vectors. Throws InputError "<source>:<line>:<column>: <what was wrong>, expected <what>".
std::vector<Eigen::VectorXd> parse_signals(std::string_view text, const std::string& source,
                                           const std::vector<std::string>& axes, Eigen::Index n,
                                           bool all_required = true);

/// The longest field a signal file may hold, blanks included (a shortest round-trip double has
/// at most 24 characters).
inline constexpr std::size_t max_field_bytes = 128;

/// The most bytes a signal file of n rows for these axes may have: a header of the names plus
/// (n + 1) rows of (axes + 1) fields of max_field_bytes. Reading stops there.
std::size_t signal_file_bound(const std::vector<std::string>& axes, Eigen::Index n);

/// Reads and parses a signal file (CSV, or .npy / .mat by signal_format), at most signal_file_bound(axes, n) bytes of it (a larger
/// file, `/dev/zero` or an endless FIFO is an InputError); devices and FIFOs are read, never
/// mapped.
std::vector<Eigen::VectorXd> read_signals(const std::filesystem::path& path,
                                          const std::vector<std::string>& axes, Eigen::Index n,
                                          bool all_required = true);

/// The CSV text of the given columns (all of one length). With sample_time, a leading `time`
/// column t * sample_time is written. Numbers are in shortest round-trip form, so that reading
/// the file back gives the same doubles bit for bit.
std::string format_signals(const std::vector<std::string>& axes,
                           const std::vector<Eigen::VectorXd>& columns,
                           std::optional<double> sample_time = std::nullopt);

/// format_signals written atomically (files.hpp); format_npy or format_mat for a path ending
/// in .npy or .mat.
void write_signals(const std::filesystem::path& path, const std::vector<std::string>& axes,
                   const std::vector<Eigen::VectorXd>& columns,
                   std::optional<double> sample_time = std::nullopt);

}  // namespace ilc::app
