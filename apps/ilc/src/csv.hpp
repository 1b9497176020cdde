// Signal files: CSV with a header line naming the axes, then n rows of numbers. A leading
// `time` column is allowed and ignored on reading.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "signals.hpp"

namespace ilc::app {

struct OutputFile;
class AtomicFileWriter;

/// How a signal file is stored, chosen by its extension (case-insensitive): `.npy` (npy.hpp),
/// `.mat` (matfile.hpp), anything else CSV. read_signals and write_signals follow it.
enum class SignalFormat { csv, npy, mat };
SignalFormat signal_format(const std::filesystem::path& path);
/// The format that a name's extension names (.csv, .npy or .mat, case-insensitive), or nullopt
/// for any other name. A trailing '/' is ignored ("trial3.npy/" names npy).
std::optional<SignalFormat> named_signal_format(const std::filesystem::path& path);
/// "csv", "npy", "mat" and back (parse_signal_format: nullopt for anything else).
const char* to_string(SignalFormat format);
std::optional<SignalFormat> parse_signal_format(std::string_view name);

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

/// Reads and parses a signal file (CSV, or .npy / .mat by signal_format), at most
/// signal_file_bound(axes, n) bytes of it (a larger file, `/dev/zero` or an endless FIFO is an
/// InputError); devices and FIFOs are read, never mapped.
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
/// The same in the given format, whatever the name of path.
void write_signals(const std::filesystem::path& path, SignalFormat format,
                   const std::vector<std::string>& axes,
                   const std::vector<Eigen::VectorXd>& columns,
                   std::optional<double> sample_time = std::nullopt);
/// An --out file (files.hpp, check_output): written to out.target in the format of the name
/// given on the command line, out.given. A symbolic link u.npy whose target is u.csv gets
/// .npy bytes: the format follows the name the user wrote, not the file it resolves to.
void write_signals(const OutputFile& out, const std::vector<std::string>& axes,
                   const std::vector<Eigen::VectorXd>& columns,
                   std::optional<double> sample_time = std::nullopt);

/// The first half of write_signals: the file's contents written into its temporary file and
/// fsync'ed (AtomicFileWriter::sync), not yet in place. commit() on the result replaces the
/// file; destroying it without commit() leaves the file as it was. An update prepares u_{k+1}
/// on a thread of its own while the store commits the trial, and commits it after the store.
std::unique_ptr<AtomicFileWriter> prepare_signals(const std::filesystem::path& path,
                                                  SignalFormat format,
                                                  const std::vector<std::string>& axes,
                                                  const ColumnRefs& columns,
                                                  std::optional<double> sample_time);
/// prepare_signals for an --out file, in the format of the name given (as write_signals).
std::unique_ptr<AtomicFileWriter> prepare_signals(const OutputFile& out,
                                                  const std::vector<std::string>& axes,
                                                  const ColumnRefs& columns,
                                                  std::optional<double> sample_time);

}  // namespace ilc::app
