// Crash safety: `ilc update` killed with SIGKILL at random moments, each interrupted update
// repeated; no trial lost or recorded twice, and the final input equals that of an
// uninterrupted run bit for bit.
#include <gtest/gtest.h>

#include <csignal>
#include <cstdio>
#include <random>
#include <regex>

#include "tool.hpp"

namespace ilc::test {
namespace {

constexpr int n = 300;
constexpr int trials = 12;
const std::vector<std::string> names = {"a", "b", "c"};

const char* job_yaml = R"(samples: 300
axes:
  - name: a
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    zeta: 1000
    weight_filter: {order: 2, cutoff: 0.2}
    delta_g: 0.5
    backend: dense
  - name: b
    model: {num: [0.0, 0.2], den: [1.0, -0.7]}
    algorithm: kalman
    zeta: 100
  - name: c
    algorithm: traditional
    l_filter: {gain: 0.5, shift: 1}
)";

/// The measured data of trial k for inputs u: deterministic in (k, u).
std::vector<Eigen::VectorXd> plant(int k, const std::vector<Eigen::VectorXd>& u) {
  std::mt19937_64 rng(1000 + static_cast<unsigned>(k));
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<Eigen::VectorXd> y(3);
  for (int a = 0; a < 3; ++a) {
    y[a].resize(n);
    double x = 0.0;
    for (int t = 0; t < n; ++t) {
      y[a][t] = x + std::sin(0.05 * t + a) + noise(rng);
      x = 0.85 * x + 0.12 * u[a][t];
    }
  }
  return y;
}

std::size_t count_trials(const fs::path& dir) {
  auto r = run_ilc({"history", "--store", "s.db", "--json"}, dir);
  EXPECT_EQ(r.status, 0) << r.err;
  std::regex re("\"iteration\": (\\d+), \"axis\": \"a\"");
  std::size_t count = 0;
  long expect = 0;
  for (auto it = std::sregex_iterator(r.out.begin(), r.out.end(), re); it != std::sregex_iterator();
       ++it, ++expect) {
    EXPECT_EQ(std::stol((*it)[1]), expect) << "trials must be 0, 1, 2, ... each once";
    ++count;
  }
  return count;
}

std::vector<Eigen::VectorXd> run_all(const fs::path& dir, std::mt19937_64* kill_rng, int* kills,
                                     std::chrono::microseconds* typical,
                                     int trials = ::ilc::test::trials) {
  write_text(dir / "job.yaml", job_yaml);
  auto r = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, dir);
  EXPECT_EQ(r.status, 0) << r.err;
  auto u = read_csv(dir / "u.csv", names, n);
  const std::vector<std::string> update = {"update", "--store", "s.db", "--measured",
                                           "y.csv",  "--out",   "u.csv"};
  for (int k = 0; k < trials; ++k) {
    write_text(dir / "y.csv", csv(names, plant(k, u)));
    if (kill_rng) {
      // Kill at a random moment within the typical run time, a few times, then let it finish.
      std::uniform_int_distribution<long> when(0, static_cast<long>(typical->count() * 11 / 10));
      for (int attempt = 0; attempt < 3; ++attempt) {
        r = run_ilc_killed_after(update, dir, std::chrono::microseconds(when(*kill_rng)));
        if (r.signal == 0) {
          EXPECT_EQ(r.status, 0) << r.err;
          break;
        }
        ++*kills;
        // The store holds the state before or after trial k, never a mix.
        const auto recorded = count_trials(dir);
        EXPECT_TRUE(recorded == static_cast<std::size_t>(k) ||
                    recorded == static_cast<std::size_t>(k + 1))
            << "after a kill in trial " << k << ": " << recorded << " trials recorded";
        // The output file is the old one or the new one, never a part of one.
        EXPECT_NO_THROW(read_csv(dir / "u.csv", names, n));
      }
    }
    const auto start = std::chrono::steady_clock::now();
    r = run_ilc(update, dir);  // the repeated update (or the plain one)
    if (!kill_rng)
      *typical = std::chrono::duration_cast<std::chrono::microseconds>(
          std::chrono::steady_clock::now() - start);
    EXPECT_EQ(r.status, 0) << r.err;
    u = read_csv(dir / "u.csv", names, n);
  }
  EXPECT_EQ(count_trials(dir), static_cast<std::size_t>(trials));
  return u;
}

TEST(Crash, SigkillDuringUpdatesLosesNothingAndRecordsNothingTwice) {
  ScratchDir plain, killed;
  std::chrono::microseconds typical{0};
  const auto reference = run_all(plain.path(), nullptr, nullptr, &typical);
  std::mt19937_64 rng(7);
  int kills = 0;
  const auto u = run_all(killed.path(), &rng, &kills, &typical);
  for (int a = 0; a < 3; ++a) EXPECT_TRUE(bit_equal(u[a], reference[a])) << names[a];
  EXPECT_GT(kills, 0) << "the test killed no update; typical run " << typical.count() << " us";
  RecordProperty("kills", kills);
  std::printf("killed %d updates (typical update %ld us)\n", kills,
              static_cast<long>(typical.count()));
}

// The three windows of an update, hit deterministically: killed with the transaction open,
// right after the commit (the trial recorded, its output not written) and with the output
// complete in its temporary file. Each time, repeating the update gives the uninterrupted
// result and records the trial once.
TEST(Crash, KilledAtEachWindowOfAnUpdateRecoversByRepeatingIt) {
  ScratchDir plain, killed;
  std::chrono::microseconds typical{0};
  constexpr int trials = 6;  // each window twice
  const auto reference = run_all(plain.path(), nullptr, nullptr, &typical, trials);

  const fs::path dir = killed.path();
  write_text(dir / "job.yaml", job_yaml);
  ASSERT_EQ(run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, dir).status, 0);
  auto u = read_csv(dir / "u.csv", names, n);
  const std::vector<std::string> update = {"update", "--store", "s.db", "--measured",
                                           "y.csv",  "--out",   "u.csv"};
  const char* faults[] = {"before-commit", "after-commit", "before-rename"};
  for (int k = 0; k < trials; ++k) {
    write_text(dir / "y.csv", csv(names, plant(k, u)));
    const std::string before = read_text(dir / "u.csv");
    const char* fault = faults[k % 3];
    auto r = run_ilc(update, dir, {std::string("ILC_FAULT=") + fault}, ilc_with_faults);
    ASSERT_EQ(r.signal, SIGKILL) << fault << ": " << r.err;
    EXPECT_EQ(read_text(dir / "u.csv"), before)
        << fault << ": the output must still be the old one";
    EXPECT_EQ(count_trials(dir), static_cast<std::size_t>(k + (k % 3 == 0 ? 0 : 1))) << fault;
    r = run_ilc(update, dir);
    ASSERT_EQ(r.status, 0) << r.err;
    if (k % 3 != 0) {
      EXPECT_NE(r.err.find("recorded already"), std::string::npos) << fault << ": " << r.err;
    }
    u = read_csv(dir / "u.csv", names, n);
  }
  EXPECT_EQ(count_trials(dir), static_cast<std::size_t>(trials));
  for (int a = 0; a < 3; ++a) EXPECT_TRUE(bit_equal(u[a], reference[a])) << names[a];
}

// The store commits by truncating its rollback journal (journal_mode=TRUNCATE). An update
// killed while its transaction has written pages into the store file (at 2 x 8 x 500 000 bytes
// a trial overflows SQLite's 4 MB page cache, which spills into the file: what a crash in the
// middle of the commit's page writes leaves) is rolled back by the next command from the hot
// journal: the store file is the one before the update byte for byte, and the update repeated
// records the trial once with the uninterrupted result.
TEST(Crash, AnUpdateKilledWithItsPagesInTheStoreFileIsRolledBack) {
  static constexpr int big = 500000;
  const std::string job =
      "samples: 500000\naxes:\n  - name: a\n    algorithm: traditional\n"
      "    l_filter: {gain: 0.5, shift: 1}\n";
  auto y = [](int k) {
    Eigen::VectorXd v(big);
    for (int t = 0; t < big; ++t) v[t] = std::sin(0.001 * t + k) + 0.25 * k;
    return std::vector<Eigen::VectorXd>{v};
  };
  ScratchDir plain, killed;
  const std::vector<std::string> update = {"update", "--store", "s.db", "--measured",
                                           "y.csv",  "--out",   "u.csv"};
  for (const fs::path& dir : {plain.path(), killed.path()}) {
    write_text(dir / "job.yaml", job);
    ASSERT_EQ(run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, dir).status, 0);
    write_text(dir / "y.csv", csv({"a"}, y(0)));
    auto r = run_ilc(update, dir);
    ASSERT_EQ(r.status, 0) << r.err;
    // Committed by truncation: the journal stays, empty (DELETE mode would remove it).
    ASSERT_TRUE(fs::exists(dir / "s.db-journal"));
    EXPECT_EQ(fs::file_size(dir / "s.db-journal"), 0u);
    write_text(dir / "y.csv", csv({"a"}, y(1)));
  }
  ASSERT_EQ(run_ilc(update, plain.path()).status, 0);

  const fs::path dir = killed.path();
  const std::string store_before = read_text(dir / "s.db"), u_before = read_text(dir / "u.csv");
  auto r = run_ilc(update, dir, {"ILC_FAULT=before-commit"}, ilc_with_faults);
  ASSERT_EQ(r.signal, SIGKILL) << r.err;
  ASSERT_GT(fs::file_size(dir / "s.db-journal"), 0u) << "the kill must leave a hot journal";
  ASSERT_NE(read_text(dir / "s.db"), store_before) << "the trial's pages must be in the file";
  EXPECT_EQ(read_text(dir / "u.csv"), u_before);
  // A reader rolls the journal back: the store as it was, its journal empty or gone.
  r = run_ilc({"history", "--store", "s.db"}, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(read_text(dir / "s.db") == store_before) << "the rollback must restore the file";
  EXPECT_TRUE(!fs::exists(dir / "s.db-journal") || fs::file_size(dir / "s.db-journal") == 0);
  EXPECT_EQ(count_trials(dir), 1u);
  // The update repeated: recorded once, the uninterrupted output.
  r = run_ilc(update, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err.find("recorded already"), std::string::npos) << r.err;
  EXPECT_EQ(count_trials(dir), 2u);
  EXPECT_TRUE(read_text(dir / "u.csv") == read_text(plain.path() / "u.csv"));
  EXPECT_EQ(fs::file_size(dir / "s.db-journal"), 0u);
}

// The crash points exist only in the test build: the Release ilc ignores ILC_FAULT.
TEST(Crash, ReleaseToolHasNoFaultPoints) {
  ScratchDir dir;
  write_text(dir / "job.yaml", job_yaml);
  ASSERT_EQ(run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, dir.path()).status,
            0);
  const auto u = read_csv(dir / "u.csv", names, n);
  write_text(dir / "y.csv", csv(names, plant(0, u)));
  for (const char* fault : {"before-commit", "after-commit", "before-rename"}) {
    auto r =
        run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv", "--force"},
                dir.path(), {std::string("ILC_FAULT=") + fault});
    EXPECT_EQ(r.signal, 0) << fault;
    EXPECT_EQ(r.status, 0) << fault << ": " << r.err;
  }
  EXPECT_EQ(count_trials(dir.path()), 3u);
}

}  // namespace
}  // namespace ilc::test
