#include "tool.hpp"

#include <fcntl.h>
#include <grp.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstring>
#include <thread>

#include "csv.hpp"
#include "files.hpp"
#include "numbers.hpp"

extern char** environ;

namespace ilc::test {

ScratchDir::ScratchDir() {
  std::string tmpl = (fs::temp_directory_path() / "ilc-app-test-XXXXXX").string();
  if (!::mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
  path_ = tmpl;
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

namespace {

pid_t spawn(const std::vector<std::string>& args, const fs::path& dir, const fs::path& out,
            const fs::path& err, const std::vector<std::string>& env = {},
            const std::string& exe = ILC_EXE) {
  std::vector<std::string> env_strings(env);
  for (char** e = environ; *e; ++e) env_strings.emplace_back(*e);
  std::vector<char*> envp;
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::vector<std::string> full = {exe};
  full.insert(full.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : full) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addchdir_np(&fa, dir.c_str());
  pid_t pid = 0;
  int rc = posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw std::runtime_error(std::string("posix_spawn failed: ") + std::strerror(rc));
  return pid;
}

Result collect(pid_t pid, int wstatus, const fs::path& out, const fs::path& err) {
  (void)pid;
  Result r;
  if (WIFEXITED(wstatus)) r.status = WEXITSTATUS(wstatus);
  if (WIFSIGNALED(wstatus)) r.signal = WTERMSIG(wstatus);
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

}  // namespace

Result run_ilc(const std::vector<std::string>& args, const fs::path& dir,
               const std::vector<std::string>& env, const std::string& exe) {
  const fs::path out = dir / ".ilc-stdout", err = dir / ".ilc-stderr";
  pid_t pid = spawn(args, dir, out, err, env, exe);
  int ws = 0;
  while (::waitpid(pid, &ws, 0) < 0 && errno == EINTR) {
  }
  return collect(pid, ws, out, err);
}

Result run_ilc_killed_after(const std::vector<std::string>& args, const fs::path& dir,
                            std::chrono::microseconds delay) {
  const fs::path out = dir / ".ilc-stdout", err = dir / ".ilc-stderr";
  pid_t pid = spawn(args, dir, out, err);
  const auto deadline = std::chrono::steady_clock::now() + delay;
  int ws = 0;
  for (;;) {
    pid_t done = ::waitpid(pid, &ws, WNOHANG);
    if (done == pid) return collect(pid, ws, out, err);
    if (std::chrono::steady_clock::now() >= deadline) break;
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
  ::kill(pid, SIGKILL);
  while (::waitpid(pid, &ws, 0) < 0 && errno == EINTR) {
  }
  return collect(pid, ws, out, err);
}

Started::Started(const std::vector<std::string>& args, const fs::path& dir, const std::string& tag,
                 const std::vector<std::string>& env, const std::string& exe)
    : out_(dir / (".ilc-stdout-" + tag)), err_(dir / (".ilc-stderr-" + tag)) {
  pid_ = spawn(args, dir, out_, err_, env, exe);
}

Started::~Started() {
  if (pid_ > 0) {
    ::kill(pid_, SIGKILL);
    int ws = 0;
    while (::waitpid(pid_, &ws, 0) < 0 && errno == EINTR) {
    }
  }
}

Result Started::wait() {
  int ws = 0;
  while (::waitpid(pid_, &ws, 0) < 0 && errno == EINTR) {
  }
  const pid_t pid = pid_;
  pid_ = -1;
  return collect(pid, ws, out_, err_);
}

std::string Started::err_so_far() const { return read_text(err_); }

void write_text(const fs::path& path, const std::string& text) {
  app::write_file_atomic(path, text);
}

std::string read_text(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return {};
  return app::read_file(path);
}

std::string csv(const std::vector<std::string>& names, const std::vector<Eigen::VectorXd>& cols) {
  return app::format_signals(names, cols);
}

std::vector<Eigen::VectorXd> read_csv(const fs::path& path, const std::vector<std::string>& names,
                                      Eigen::Index n) {
  return app::read_signals(path, names, n);
}

::testing::AssertionResult bit_equal(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  if (a.size() != b.size())
    return ::testing::AssertionFailure() << "sizes differ: " << a.size() << " vs " << b.size();
  for (Eigen::Index i = 0; i < a.size(); ++i)
    if (std::memcmp(&a[i], &b[i], sizeof(double)) != 0)
      return ::testing::AssertionFailure()
             << "first difference at sample " << i << ": " << app::format_number(a[i]) << " vs "
             << app::format_number(b[i]);
  return ::testing::AssertionSuccess();
}

Result run_ilc_unprivileged(const std::vector<std::string>& args, const fs::path& dir,
                            const fs::path& out_dir) {
  std::vector<std::string> full = {ILC_EXE};
  full.insert(full.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : full) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string out = (out_dir / "stdout").string(), err = (out_dir / "stderr").string();
  const bool root = ::geteuid() == 0;
  pid_t pid = ::fork();
  if (pid == 0) {
    int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0666);
    int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0666);
    if (o < 0 || e < 0 || ::dup2(o, 1) < 0 || ::dup2(e, 2) < 0) ::_exit(126);
    if (root && (::setgroups(0, nullptr) != 0 || ::setgid(65534) != 0 || ::setuid(65534) != 0))
      ::_exit(125);
    if (::chdir(dir.c_str()) != 0) ::_exit(124);
    ::execv(ILC_EXE, argv.data());
    ::_exit(127);
  }
  int ws = 0;
  while (::waitpid(pid, &ws, 0) < 0 && errno == EINTR) {
  }
  Result r;
  if (WIFEXITED(ws)) r.status = WEXITSTATUS(ws);
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

void sql(const fs::path& db, const std::string& statement) {
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(h, statement.c_str(), nullptr, nullptr, nullptr), SQLITE_OK)
      << sqlite3_errmsg(h);
  sqlite3_close(h);
}

}  // namespace ilc::test
