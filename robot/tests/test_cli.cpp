// ilc-experiment as a user runs it: bad input is exit status 2 with one line on stderr that
// names the option, the value and what was expected. (Nothing here simulates: every case fails
// before the first trial.)
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace {

struct CliRun {
  int status = -1;
  std::string err;
};

CliRun run(const std::string& args) {
  // Per process: ctest runs the tests of this file in parallel processes.
  const std::string err_file =
      ::testing::TempDir() + "ilc_experiment_cli." + std::to_string(::getpid()) + ".err";
  const std::string cmd = std::string("'") + ILC_EXPERIMENT_EXE + "' " + args + " --out '" +
                          ::testing::TempDir() + "ilc_experiment_cli_out' >/dev/null 2>'" +
                          err_file + "'";
  const int rc = std::system(cmd.c_str());
  CliRun r;
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  std::ifstream f(err_file);
  std::stringstream s;
  s << f.rdbuf();
  r.err = s.str();
  std::remove(err_file.c_str());
  return r;
}

void expect_bad_input(const std::string& args, const std::string& message) {
  const CliRun r = run(args);
  EXPECT_EQ(r.status, 2) << args << ": " << r.err;
  EXPECT_EQ(r.err, "ilc-experiment: error: " + message + "\n") << args;
}

TEST(ExperimentCli, BadInputIsExitTwoWithOneLine) {
  expect_bad_input("--iterations 0", "iterations 0 must be in 1..1000");
  expect_bad_input("--r-n -1", "r_n -1 must be a finite number > 0");
  expect_bad_input("--cutoff 1.5", "cutoff 1.5 must be in (0, 1) as a fraction of Nyquist");
  expect_bad_input("--kappa 2", "kappa 2 must be in (0, 1]");
  expect_bad_input("--kappa-inf 1", "kappa_inf 1 must be in (0, 1)");
  expect_bad_input("--noise-trials 1", "noise trials 1 must be in 2..100");
  expect_bad_input("--encoder-noise -1e-5",
                   "encoder noise -1e-05 must be a finite number >= 0");
  expect_bad_input("--robot /nonexistent/arm.xml",
                   "--robot /nonexistent/arm.xml: no such file, expected an MJCF robot model");
}

TEST(ExperimentCli, ParseErrorsAreExitTwoWithOneLine) {
  for (const char* args : {"--bogus", "--iterations many", "--design fancy",
                           "--algorithms adaptive,foo", "--seed", "extra-positional"}) {
    const CliRun r = run(args);
    EXPECT_EQ(r.status, 2) << args << ": " << r.err;
    EXPECT_EQ(r.err.rfind("ilc-experiment: error: ", 0), 0u) << args << ": " << r.err;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << args << ": more than one line: " << r.err;
  }
}

TEST(ExperimentCli, HelpListsEveryDesignValue) {
  const std::string out_file =
      ::testing::TempDir() + "ilc_experiment_help." + std::to_string(::getpid()) + ".out";
  const std::string cmd = std::string("'") + ILC_EXPERIMENT_EXE + "' --help > '" + out_file + "'";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream f(out_file);
  std::stringstream s;
  s << f.rdbuf();
  for (const char* opt : {"--out",          "--robot",     "--iterations",    "--seed",
                          "--paper-models", "--design",    "--algorithms",    "--r-n",
                          "--r-delta-d",    "--kappa-inf", "--zeta",          "--cutoff",
                          "--delta-g",      "--p0",        "--kappa",         "--l-gain",
                          "--l-shift",      "--q-cutoff",  "--encoder-noise", "--noise-trials",
                          "--no-plots"}) {
    EXPECT_NE(s.str().find(opt), std::string::npos) << opt;
  }
}

}  // namespace
