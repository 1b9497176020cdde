// Helpers of the end-to-end tests: a scratch directory, files, and running the `ilc`
// executable (ILC_EXE) as a user would, with its exit status and output captured.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

namespace ilc::test {

namespace fs = std::filesystem;

/// A fresh directory, removed at the end of the test.
class ScratchDir {
 public:
  ScratchDir();
  ~ScratchDir();
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

struct Result {
  int status = -1;  ///< exit status; -1 when killed by a signal
  int signal = 0;   ///< the signal that ended it, 0 when it exited
  std::string out, err;
};

/// Runs `ilc args...` in dir and waits for it; `env` entries ("NAME=value") are added to the
/// environment. `exe` is the tool to run: the Release `ilc` (ILC_EXE) unless told otherwise.
Result run_ilc(const std::vector<std::string>& args, const fs::path& dir,
               const std::vector<std::string>& env = {}, const std::string& exe = ILC_EXE);

/// Runs the Release `ilc args...` in dir as the unprivileged user nobody (65534) when the test
/// runs as root (root ignores file modes), else as the current user; its stdout and stderr go to
/// files in out_dir, which that user must be able to write.
Result run_ilc_unprivileged(const std::vector<std::string>& args, const fs::path& dir,
                            const fs::path& out_dir);

/// The test build of the tool with the ILC_FAULT crash points (the Release ilc has none).
inline const std::string ilc_with_faults = ILC_FAULT_EXE;

/// An `ilc` started in the background (its stdout and stderr go to files in dir named after
/// `tag`); wait() collects it.
class Started {
 public:
  Started(const std::vector<std::string>& args, const fs::path& dir, const std::string& tag,
          const std::vector<std::string>& env = {}, const std::string& exe = ILC_EXE);
  ~Started();
  Started(const Started&) = delete;
  Started& operator=(const Started&) = delete;
  Result wait();
  /// The stderr written so far.
  std::string err_so_far() const;
  int pid() const { return pid_; }

 private:
  int pid_ = -1;
  fs::path out_, err_;
};

/// Starts `ilc args...` in dir and kills it with SIGKILL after `delay` (unless it ended
/// first). Returns what happened.
Result run_ilc_killed_after(const std::vector<std::string>& args, const fs::path& dir,
                            std::chrono::microseconds delay);

void write_text(const fs::path& path, const std::string& text);
std::string read_text(const fs::path& path);

/// CSV text of the columns (shortest round-trip numbers) and its parse (via ilc_app).
std::string csv(const std::vector<std::string>& names, const std::vector<Eigen::VectorXd>& cols);
std::vector<Eigen::VectorXd> read_csv(const fs::path& path, const std::vector<std::string>& names,
                                      Eigen::Index n);

/// Runs SQL statements on a store (to damage or inspect it); a failure fails the test.
void sql(const fs::path& db, const std::string& statement);

/// Bitwise equality of two vectors, with a message naming the first difference.
::testing::AssertionResult bit_equal(const Eigen::VectorXd& a, const Eigen::VectorXd& b);

}  // namespace ilc::test
