// The store's promises (docs/cli.md, "What the store guarantees"): every trusted row and signal
// is checksummed over its key and its bytes and verified when read; a damaged store is exit 1
// naming the store, the trial and the axis, and nothing is written; random bit flips and
// truncations never give a different u with exit 0; history and export open the store
// read-only; data of any earlier trial is found bit for bit.
#include <fcntl.h>
#include <grp.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>
#include <xxhash.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "commands.hpp"
#include "csv.hpp"
#include "errors.hpp"
#include "files.hpp"
#include "store.hpp"
#include "tool.hpp"

namespace ilc::test {
namespace {

constexpr Eigen::Index n = 20;
const std::vector<std::string> names = {"joint1", "joint2", "joint3"};

// Three axes: a reference (axes.reference), a Kalman filter (signal z_hat), a clipped
// traditional ILC (signal output). (The full-covariance state P is not reachable from a job.)
const char* job_yaml = R"(samples: 20
sample_time: 0.01
axes:
  - name: joint1
    reference: ref.csv
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: adaptive
    zeta: 1000
    weight_filter: {order: 2, cutoff: 0.2}
  - name: joint2
    model: {num: [0.0, 0.05, 0.03], den: [1.0, -1.2, 0.4]}
    algorithm: kalman
    zeta: 100
    p0: 10
  - name: joint3
    algorithm: traditional
    l_filter: {gain: 0.9, shift: 1}
    u_max: 0.05
)";

std::string job_text(Eigen::Index samples) {
  std::string j = job_yaml;
  return j.replace(j.find("samples: 20"), 11, "samples: " + std::to_string(samples));
}

std::vector<Eigen::VectorXd> signals(unsigned seed, Eigen::Index samples = n) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> d(0.0, 0.3);
  std::vector<Eigen::VectorXd> cols(names.size(), Eigen::VectorXd(samples));
  for (auto& c : cols)
    for (Eigen::Index t = 0; t < samples; ++t) c[t] = d(rng);
  return cols;
}

// A scratch directory in /dev/shm when there is one: the store's fsyncs cost nothing there, which
// keeps these hundreds of updates fast. Else like ScratchDir.
class ShmDir {
 public:
  ShmDir() {
    std::error_code ec;
    const fs::path base = fs::is_directory("/dev/shm", ec) && ::access("/dev/shm", W_OK) == 0
                              ? fs::path("/dev/shm")
                              : fs::temp_directory_path();
    std::string tmpl = (base / "ilc-store-test-XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~ShmDir() {
    std::error_code ec;
    fs::permissions(path_, fs::perms::owner_all, ec);
    fs::remove_all(path_, ec);
  }
  ShmDir(const ShmDir&) = delete;
  ShmDir& operator=(const ShmDir&) = delete;
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

struct Outcome {
  int status = -1;
  std::string out, err;
};

// A command run in this process, its exceptions mapped to exit statuses as main does (any
// other exception is a test failure: status -1).
template <class F>
Outcome in_process(F&& command) {
  Outcome o;
  std::ostringstream out, err;
  try {
    o.status = command(out, err);
  } catch (const app::InputError& e) {
    o.status = 2;
    err << "ilc: error: " << e.what() << "\n";
  } catch (const app::Failure& e) {
    o.status = 1;
    err << "ilc: error: " << e.what() << "\n";
  } catch (const std::exception& e) {
    o.status = -1;
    err << "unexpected exception: " << e.what() << "\n";
  }
  o.out = out.str();
  o.err = err.str();
  return o;
}

Outcome update(const fs::path& store, const fs::path& measured, const fs::path& out,
               bool force = false) {
  app::UpdateOptions o;
  o.store = store;
  o.measured = measured;
  o.out = out;
  o.force = force;
  return in_process([&](std::ostream& so, std::ostream& se) { return app::run_update(o, so, se); });
}

Outcome history(const fs::path& store) {
  app::HistoryOptions o;
  o.store = store;
  o.json = true;
  return in_process(
      [&](std::ostream& so, std::ostream& se) { return app::run_history(o, so, se); });
}

std::string bytes_of(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

void put_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// A store s.db after init and `trials` updates (y_k = signals(k)), in dir.
void make_store(const ShmDir& dir, int trials, Eigen::Index samples = n) {
  write_text(dir / "job.yaml", job_text(samples));
  write_text(dir / "ref.csv", csv(names, signals(100, samples)));
  app::InitOptions init;
  init.job = dir / "job.yaml";
  init.store = dir / "s.db";
  init.out = dir / "u0.csv";
  auto r =
      in_process([&](std::ostream& so, std::ostream& se) { return app::run_init(init, so, se); });
  ASSERT_EQ(r.status, 0) << r.err;
  for (int k = 0; k < trials; ++k) {
    write_text(dir / "y.csv", csv(names, signals(static_cast<unsigned>(k), samples)));
    r = update(dir / "s.db", dir / "y.csv", dir / "u.csv");
    ASSERT_EQ(r.status, 0) << r.err;
  }
  write_text(dir / "y.csv", csv(names, signals(1000, samples)));  // the next trial's data
}

// The damaged store: exit 1, one line naming the store (never the measured file), the store's
// bytes unchanged and no output written.
void expect_damage_refused(const ShmDir& dir, const std::string& expect) {
  const std::string before = bytes_of(dir / "s.db");
  fs::remove(dir / "u_next.csv");
  auto r = update(dir / "s.db", dir / "y.csv", dir / "u_next.csv");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find(expect), std::string::npos) << "stderr: " << r.err << "expected: " << expect;
  EXPECT_EQ(r.err.rfind("ilc: error: " + (dir / "s.db").string() + ": the store is damaged", 0), 0u)
      << r.err;
  EXPECT_EQ(r.err.find("y.csv"), std::string::npos)
      << "a damaged store must not be blamed on the measured file";
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_TRUE(bytes_of(dir / "s.db") == before) << "nothing may be written";
  EXPECT_FALSE(fs::exists(dir / "u_next.csv")) << "no output from a damaged store";
}

// ---- Checksums and lengths of stored signals ---------------------------------------------

TEST(StoreDamage, ReferenceOfWrongLengthOrTypeIsDamageNotAnOverflow) {
  // Today: 3999 bytes is a heap overflow, 'hello' a segfault, an empty blob drops the reference.
  for (const std::string value : {"randomblob(3999)", "'hello'", "x''", "zeroblob(160)"}) {
    SCOPED_TRACE(value);
    ShmDir dir;
    make_store(dir, 1);
    sql(dir / "s.db", "UPDATE axes SET reference = " + value + " WHERE axis = 0");
    expect_damage_refused(dir, value == "zeroblob(160)"
                                   ? "axis 0 (joint1): its row fails its checksum"
                                   : "axis 0 (joint1): its reference is a ");
  }
}

TEST(StoreDamage, EveryStoredSignalIsCheckedForLengthAndChecksum) {
  struct Edit {
    const char* kind;
    int axis;
    std::string set;
    const char* expect;
  };
  const std::vector<Edit> edits = {
      {"u", 0, "data = randomblob(159)",
       "trial 1 (record 2), axis joint1: signal 'u' is a blob of 159 bytes, expected 160"},
      {"u", 0, "data = 'hello'",
       "trial 1 (record 2), axis joint1: signal 'u' is a text of 5 bytes"},
      {"u", 0, "data = x''", "signal 'u' is a blob of 0 bytes, expected 160 bytes"},
      {"u", 0, "data = zeroblob(160)",
       "trial 1 (record 2), axis joint1: signal 'u' fails its checksum"},
      {"z_hat", 0, "data = randomblob(152)",
       "trial 1 (record 2), axis joint1: signal 'z_hat' is a blob of 152 bytes"},
      {"z_hat", 1, "data = zeroblob(160)",
       "trial 1 (record 2), axis joint2: signal 'z_hat' fails its checksum"},
      {"z_hat", 1, "data = x''",
       "trial 1 (record 2), axis joint2: signal 'z_hat' fails its checksum"},
      {"output", 2, "data = zeroblob(160)",
       "trial 1 (record 2), axis joint3: signal 'output' fails its checksum"},
      {"u", 2, "checksum = checksum + 1",
       "trial 1 (record 2), axis joint3: signal 'u' fails its checksum"},
  };
  for (const auto& e : edits) {
    SCOPED_TRACE(std::string(e.kind) + ": " + e.set);
    ShmDir dir;
    make_store(dir, 2);
    sql(dir / "s.db", "UPDATE signals SET " + e.set + " WHERE trial = 2 AND axis = " +
                          std::to_string(e.axis) + " AND kind = '" + e.kind + "'");
    expect_damage_refused(dir, e.expect);
  }
}

TEST(StoreDamage, ARowMovedToAnotherKeyFailsItsChecksum) {
  // Trial 1's u with its own valid checksum, put in place of trial 2's: the checksum covers the
  // key.
  ShmDir dir;
  make_store(dir, 2);
  sql(dir / "s.db",
      "UPDATE signals SET (data, checksum) = (SELECT data, checksum FROM signals WHERE trial = 1 "
      "AND axis = 0 AND "
      "kind = 'u') WHERE trial = 2 AND axis = 0 AND kind = 'u'");
  expect_damage_refused(dir, "trial 1 (record 2), axis joint1: signal 'u' fails its checksum");
}

TEST(StoreDamage, StateScalarsTrialRowsJobAndHeadAreChecksummed) {
  const std::vector<std::pair<std::string, std::string>> edits = {
      {"UPDATE trial_axes SET next_p = next_p * (1 + 1e-15) WHERE trial = 2 AND axis = 0",
       "trial 1 (record 2), axis joint1: its learning state (iteration, p, growth, report) fails "
       "its checksum"},
      {"UPDATE trial_axes SET growth = 5 WHERE trial = 2 AND axis = 2",
       "axis joint3: its learning state"},
      {"UPDATE trial_axes SET norm_2 = 0 WHERE trial = 2 AND axis = 1",
       "axis joint2: its learning state"},
      {"UPDATE trials SET abandoned = 1 WHERE trial = 2",
       "the row of trial record 2 (iteration 1) fails its checksum"},
      {"UPDATE trials SET measured_hash = 7 WHERE trial = 1",
       "the row of trial record 1 (iteration 0) fails its checksum"},
      {"DELETE FROM trials WHERE trial = 2",
       "its list of trials (1 rows) does not match the head row (2 trials)"},
      {"DELETE FROM trial_axes WHERE trial = 2 AND axis = 1",
       "trial 1 (record 2), axis joint2: its learning state is missing"},
      {"DELETE FROM signals WHERE trial = 2 AND axis = 1 AND kind = 'z_hat'",
       "axis joint2: signal 'z_hat' is missing"},
      {"DELETE FROM signals WHERE trial = 2 AND axis = 2 AND kind = 'output'",
       "axis joint3: signal 'output' is missing"},
      {"UPDATE job SET yaml = replace(yaml, 'zeta: 1000', 'zeta: 100')",
       "the job text fails its checksum"},
      {"UPDATE head SET samples = 21", "its head row (samples, axes, trials) fails its checksum"},
      {"DELETE FROM head", "its head row is missing"},
      {"UPDATE axes SET name = 'joint9' WHERE axis = 2",
       "axis 2 (joint9): its row fails its checksum"},
  };
  for (const auto& [statement, expect] : edits) {
    SCOPED_TRACE(statement);
    ShmDir dir;
    make_store(dir, 2);
    sql(dir / "s.db", statement);
    expect_damage_refused(dir, expect);
  }
}

TEST(StoreDamage, DuplicateCheckReadsVerifiedSignalsOnly) {
  // The same data as the last trial: the rewrite path reads the stored measured signals.
  ShmDir dir;
  make_store(dir, 2);
  write_text(dir / "y.csv", csv(names, signals(1)));
  sql(dir / "s.db",
      "UPDATE signals SET data = zeroblob(160) WHERE trial = 2 AND axis = 1 AND kind = 'measured'");
  expect_damage_refused(dir,
                        "trial 1 (record 2), axis joint2: signal 'measured' fails its checksum");
}

TEST(StoreDamage, HistoryAndExportVerifyToo) {
  ShmDir dir;
  make_store(dir, 2);
  sql(dir / "s.db", "UPDATE trial_axes SET kappa = 0.5 WHERE trial = 1 AND axis = 0");
  auto r = history(dir / "s.db");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("trial 0 (record 1), axis joint1: its report fails its checksum"),
            std::string::npos)
      << r.err;
  sql(dir / "s.db", "UPDATE trial_axes SET kappa = NULL WHERE trial = 1 AND axis = 0");
  app::ExportOptions e;
  e.store = dir / "s.db";
  e.iteration = 0;
  e.dir = dir / "exp";
  r = in_process([&](std::ostream& so, std::ostream& se) { return app::run_export(e, so, se); });
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("the store is damaged"), std::string::npos) << r.err;
}

// ---- Which file is to blame --------------------------------------------------------------

TEST(StoreIdentity, DamagedHeaderIsExit1NotNotAStore) {
  struct Flip {
    std::size_t offset;
    unsigned char mask;
    const char* expect;
  };
  const std::vector<Flip> flips = {
      {0, 0x01, "the store is damaged: SQLite cannot read it"},  // the magic string
      {70, 0x10, "the store is damaged: the application id in its header is"},
      {63, 0x02,  // user_version 4 ^ 2 = 6
       "the store is damaged: the schema version in its header is 6 and its meta table disagrees"},
  };
  for (const auto& f : flips) {
    SCOPED_TRACE(f.expect);
    ShmDir dir;
    make_store(dir, 1);
    std::string bytes = bytes_of(dir / "s.db");
    bytes[f.offset] = static_cast<char>(bytes[f.offset] ^ f.mask);
    put_bytes(dir / "s.db", bytes);
    expect_damage_refused(dir, f.expect);
  }
}

TEST(StoreIdentity, OlderSchemaIsRefusedWithAClearMessage) {
  ShmDir dir;
  make_store(dir, 1);
  sql(dir / "s.db",
      "PRAGMA user_version=1; UPDATE meta SET value = '1' WHERE key = 'schema_version'");
  const std::string before = bytes_of(dir / "s.db");
  auto r = update(dir / "s.db", dir / "y.csv", dir / "u_next.csv");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find((dir / "s.db").string() + ": store schema version 1 was written by an older "
                                                 "ilc without checksums, expected version 2"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(bytes_of(dir / "s.db") == before) << "the store must be unchanged";
}

TEST(StoreIdentity, ATextFileOrAnotherDatabaseIsStillNotAStore) {
  ShmDir dir;
  make_store(dir, 0);
  put_bytes(dir / "s.db", std::string("SQLite format 3") + std::string(200, 'x'));
  auto r = history(dir / "s.db");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("not an ilc store"), std::string::npos) << r.err;
}

// ---- Random bit flips and truncations ----------------------------------------------------

// A store after three trials of n = 3000: each signal (24 kB) spills from its 16 kB page into
// overflow pages, so the newest trial's signals end the file and a truncation hits them. Also
// the u that the next update writes from it, and the store's bytes.
constexpr Eigen::Index dense_n = 3000;
class DamageBase : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ShmDir;
    make_store(*dir_, 3, dense_n);
    pristine_ = new std::string(bytes_of(*dir_ / "s.db"));
    auto h = history(*dir_ / "s.db");
    ASSERT_EQ(h.status, 0) << h.err;
    history_ = new std::string(h.out);
    auto r = update(*dir_ / "s.db", *dir_ / "y.csv", *dir_ / "u_expected.csv");
    ASSERT_EQ(r.status, 0) << r.err;
    expected_u_ = new std::string(bytes_of(*dir_ / "u_expected.csv"));
  }
  static void TearDownTestSuite() {
    delete dir_;
    delete pristine_;
    delete history_;
    delete expected_u_;
  }
  // On the damaged bytes: history gives the same table or exit 1; the update exit 0 with the
  // identical u, or exit 1 with the store unchanged and no output. Returns the update's status.
  static int check(const std::string& damaged, const std::string& what) {
    put_bytes(*dir_ / "s.db", damaged);
    fs::remove(*dir_ / "s.db-journal");
    auto h = history(*dir_ / "s.db");
    if (h.status == 0)
      EXPECT_TRUE(h.out == *history_) << what << ": exit 0 with a different history:\n" << h.out;
    else
      EXPECT_EQ(h.status, 1) << what << ": history: " << h.err;
    EXPECT_TRUE(bytes_of(*dir_ / "s.db") == damaged) << what << ": history wrote to the store";
    fs::remove(*dir_ / "u_next.csv");
    auto r = update(*dir_ / "s.db", *dir_ / "y.csv", *dir_ / "u_next.csv");
    if (r.status == 0) {
      EXPECT_TRUE(bytes_of(*dir_ / "u_next.csv") == *expected_u_)
          << what << ": exit 0 with a different u";
    } else {
      EXPECT_EQ(r.status, 1) << what << ": " << r.err;
      EXPECT_NE(r.err.find((*dir_ / "s.db").string() + ": "), std::string::npos)
          << what << ": " << r.err;
      EXPECT_EQ(r.err.find("y.csv"), std::string::npos) << what << ": " << r.err;
      EXPECT_TRUE(bytes_of(*dir_ / "s.db") == damaged) << what << ": the store was written";
      EXPECT_FALSE(fs::exists(*dir_ / "u_next.csv")) << what << ": output written";
    }
    return r.status;
  }
  static inline ShmDir* dir_ = nullptr;
  static inline std::string* pristine_ = nullptr;
  static inline std::string* history_ = nullptr;
  static inline std::string* expected_u_ = nullptr;
};

class Damage : public DamageBase, public ::testing::WithParamInterface<int> {};

// 200 stores in four shards of 50, each with one random bit flipped anywhere in the file.
TEST_P(Damage, RandomBitFlipGivesTheSameUOrExit1) {
  std::mt19937_64 rng(static_cast<std::uint64_t>(GetParam()) * 7919 + 1);
  const std::size_t bits = pristine_->size() * 8;
  int refused = 0;
  for (int i = 0; i < 50; ++i) {
    const std::size_t bit = std::uniform_int_distribution<std::size_t>(0, bits - 1)(rng);
    std::string damaged = *pristine_;
    damaged[bit / 8] = static_cast<char>(damaged[bit / 8] ^ (1 << (bit % 8)));
    refused += check(damaged,
                     "bit " + std::to_string(bit) + " (byte " + std::to_string(bit / 8) + ")") == 1;
  }
  std::cout << "[ shard " << GetParam() << " ] " << refused << " of 50 flips refused (exit 1), "
            << 50 - refused << " in bytes the update does not read (exit 0, same u)\n";
}

// Flips in the bytes that matter most: the first 100 (the SQLite header), 25 a shard, and
// inside the stored u of the last trial, found in the file as little-endian doubles.
TEST_P(Damage, BitFlipInTheHeaderOrInAStoredUIsNeverADifferentU) {
  const auto shard = static_cast<std::size_t>(GetParam());
  for (std::size_t byte = 25 * shard; byte < 25 * shard + 25; ++byte) {
    std::string damaged = *pristine_;
    damaged[byte] = static_cast<char>(damaged[byte] ^ 0x08);
    check(damaged, "header byte " + std::to_string(byte));
  }
  const auto u = read_csv(*dir_ / "u.csv", names, dense_n);  // u_3 of trial 2, as stored
  // The first 64 samples: they lie in the signal's own page, before its overflow pages.
  std::string pattern(64 * 8, '\0');
  std::memcpy(pattern.data(), u[0].data(), pattern.size());  // little-endian host
  const std::size_t at = pristine_->find(pattern);
  ASSERT_NE(at, std::string::npos) << "the stored u of joint1 is not in the file";
  const std::size_t i = std::vector<std::size_t>{0, 77, 300, pattern.size() - 1}.at(shard);
  std::string damaged = *pristine_;
  damaged[at + i] = static_cast<char>(damaged[at + i] ^ 0x01);
  EXPECT_EQ(check(damaged, "stored u byte " + std::to_string(i)), 1);
}

// Truncated stores (SQLite reads the missing tail as zeros): by 1 to 1000 bytes.
TEST_P(Damage, TruncatedStoreGivesTheSameUOrExit1) {
  std::mt19937_64 rng(static_cast<std::uint64_t>(GetParam()) + 99);
  std::vector<std::size_t> cuts;
  if (GetParam() == 0) cuts = {1, 2, 7, 8, 100, 511, 512, 513, 999, 1000};
  while (cuts.size() < 25) cuts.push_back(std::uniform_int_distribution<std::size_t>(1, 1000)(rng));
  int refused = 0;
  for (std::size_t cut : cuts)
    refused += check(pristine_->substr(0, pristine_->size() - cut),
                     "truncated by " + std::to_string(cut)) == 1;
  std::cout << "[ shard " << GetParam() << " ] " << refused << " of " << cuts.size()
            << " truncations refused (exit 1), the others exit 0 with the same u\n";
}

INSTANTIATE_TEST_SUITE_P(Shards, Damage, ::testing::Range(0, 4));

// ---- Duplicate data of any earlier trial ---------------------------------------------------

TEST(StoreFindMeasured, FindsTheEarlierActiveTrialBitForBit) {
  ShmDir dir;
  make_store(dir, 4);  // trials 0..3 with y = signals(0..3)
  app::Store store(dir / "s.db");
  for (unsigned k = 0; k < 4; ++k) {
    const auto y = signals(k);
    const auto t = store.find_measured(app::hash_signals(y), y);
    ASSERT_TRUE(t) << k;
    EXPECT_EQ(t->iteration, static_cast<long>(k));
    EXPECT_EQ(t->trial, static_cast<std::int64_t>(k) + 1);
  }
  // One bit different: no match, even with the hash of the original.
  auto y = signals(1);
  const auto hash = app::hash_signals(y);
  std::uint64_t bits;
  std::memcpy(&bits, &y[2][7], 8);
  bits ^= 1;
  std::memcpy(&y[2][7], &bits, 8);
  EXPECT_FALSE(store.find_measured(hash, y));
  EXPECT_FALSE(store.find_measured(app::hash_signals(y), y));
  // The wrong hash is not looked at further.
  EXPECT_FALSE(store.find_measured(hash ^ 1, signals(1)));
  // Abandoned trials are not active.
  store.begin();
  EXPECT_EQ(store.abandon_after(1), 2);
  store.commit();
  EXPECT_FALSE(store.find_measured(app::hash_signals(signals(2)), signals(2)));
  EXPECT_TRUE(store.find_measured(app::hash_signals(signals(1)), signals(1)));
}

TEST(StoreFindMeasured, UpdateRefusesDataOfAnEarlierTrialUnlessForced) {
  ShmDir dir;
  make_store(dir, 3);
  write_text(dir / "y.csv", csv(names, signals(0)));
  const std::string before = bytes_of(dir / "s.db");
  auto r = update(dir / "s.db", dir / "y.csv", dir / "u_next.csv");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find((dir / "y.csv").string() +
                       ": the measured data equal those of trial 0 (recorded "),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("use --force"), std::string::npos) << r.err;
  EXPECT_TRUE(bytes_of(dir / "s.db") == before) << "the store must be unchanged";
  EXPECT_FALSE(fs::exists(dir / "u_next.csv"));
  r = update(dir / "s.db", dir / "y.csv", dir / "u_next.csv", true);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("recorded trial 3"), std::string::npos) << r.out;
  // The last trial's data again: still the repeat-the-output rule (exit 0, nothing recorded).
  const std::string after = bytes_of(dir / "s.db");
  r = update(dir / "s.db", dir / "y.csv", dir / "u_again.csv");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(bytes_of(dir / "u_again.csv"), bytes_of(dir / "u_next.csv"));
  EXPECT_TRUE(bytes_of(dir / "s.db") == after) << "the store must be unchanged";
}

// ---- The checksum itself, against an independent computation -------------------------------

TEST(StoreChecksum, SignalChecksumIsXxh3OverTheKeyAndTheLittleEndianBytes) {
  ShmDir dir;
  make_store(dir, 1);
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "s.db").c_str(), &h), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(
                h, "SELECT data, checksum FROM signals WHERE trial = 1 AND axis = 0 AND kind = 'u'",
                -1, &st, nullptr),
            SQLITE_OK);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  const std::string data(static_cast<const char*>(sqlite3_column_blob(st, 0)),
                         static_cast<std::size_t>(sqlite3_column_bytes(st, 0)));
  const auto sum = static_cast<std::uint64_t>(sqlite3_column_int64(st, 1));
  sqlite3_finalize(st);
  sqlite3_close(h);
  // The documented encoding (docs/cli.md): tagged table name, trial, axis, kind, byte count.
  auto le = [](std::uint64_t v) {
    std::string s;
    for (int i = 0; i < 8; ++i) s += static_cast<char>((v >> (8 * i)) & 0xff);
    return s;
  };
  std::string key;
  for (const std::string& part :
       {std::string("s"), le(7), std::string("signals"), std::string("i"), le(1), std::string("i"),
        le(0), std::string("s"), le(1), std::string("u"), std::string("i"), le(160)})
    key.append(part);
  EXPECT_EQ(sum,
            XXH3_64bits_withSeed(data.data(), data.size(), XXH3_64bits(key.data(), key.size())));
  // And the bytes are the u written to u.csv, as little-endian doubles.
  const auto u = read_csv(dir / "u.csv", names, n);
  ASSERT_EQ(data.size(), 160u);
  for (Eigen::Index t = 0; t < n; ++t) {
    std::uint64_t bits = 0;
    for (int i = 7; i >= 0; --i)
      bits = (bits << 8) | static_cast<unsigned char>(data[static_cast<std::size_t>(8 * t + i)]);
    double v;
    std::memcpy(&v, &bits, 8);
    EXPECT_EQ(std::memcmp(&v, &u[0][t], 8), 0) << t;
  }
}

// ---- Read-only opens -----------------------------------------------------------------------

// Runs `ilc args...` in dir as an unprivileged user when this test runs as root (root ignores
// file modes), else as ourselves; stdout and stderr go to files in out_dir.

TEST(StoreReadOnly, HistoryAndExportWorkOnAReadOnlyFileInAReadOnlyDirectory) {
  ShmDir dir;
  make_store(dir, 2);
  auto expected = history(dir / "s.db");
  ASSERT_EQ(expected.status, 0) << expected.err;
  ShmDir out;  // writable by the unprivileged user
  fs::permissions(out.path(), fs::perms::all);
  fs::permissions(dir / "s.db",
                  fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  fs::permissions(dir.path(), fs::perms::owner_read | fs::perms::owner_exec |
                                  fs::perms::group_read | fs::perms::group_exec |
                                  fs::perms::others_read | fs::perms::others_exec);
  const std::string before = bytes_of(dir / "s.db");

  auto r = run_ilc_unprivileged({"history", "--store", "s.db", "--json"}, dir.path(), out.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, expected.out);
  r = run_ilc_unprivileged(
      {"export", "--store", "s.db", "--iteration", "1", "--out", (out / "exp").string()},
      dir.path(), out.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(read_text(out / "exp" / "measured.csv"), csv(names, signals(1)));
  // The writing commands still need write access and say so.
  r = run_ilc_unprivileged(
      {"update", "--store", "s.db", "--measured", "y.csv", "--out", (out / "u.csv").string()},
      dir.path(), out.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("s.db: cannot open the store for reading and writing"), std::string::npos)
      << r.err;
  EXPECT_TRUE(bytes_of(dir / "s.db") == before) << "the store must be unchanged";
  fs::permissions(dir.path(), fs::perms::owner_all);
}

TEST(StoreReadOnly, ReadOnlyOpenNeverWrites) {
  // SQLite itself refuses any write on a read-only connection: a Store opened read-only cannot
  // record, whatever the file's mode (this holds for root too).
  ShmDir dir;
  make_store(dir, 1);
  const std::string before = bytes_of(dir / "s.db");
  app::Store store(dir / "s.db", app::Store::Access::read_only);
  EXPECT_EQ(store.history().size(), names.size());
  try {
    store.add_event("test", "must not be written");
    ADD_FAILURE() << "a read-only store recorded an event";
  } catch (const app::Failure& e) {
    EXPECT_NE(std::string(e.what()).find("attempt to write a readonly database"), std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(bytes_of(dir / "s.db") == before) << "the store must be unchanged";
}

// ---- Signals written ahead of the trial's rows ---------------------------------------------

// update writes the measured signals before the learning step (record_measured) and each axis's
// signals after its step (record_signals), then the rows (record). The same trial recorded in
// one record() call into a copy of the store is the reference: every signal and value read back
// is the same bit for bit, for an axis written ahead and for one left to record(), with the
// applied input stored and by reference, a Kalman z_hat and a clipped output.
TEST(StoreWriteAhead, SignalsWrittenAheadReadBackAsRecordWritesThem) {
  ShmDir dir;
  make_store(dir, 2);
  fs::copy_file(dir / "s.db", dir / "ref.db");
  std::vector<std::vector<app::AxisRecord>> loaded;
  for (const bool ahead : {false, true}) {
    app::Store store(dir / (ahead ? "s.db" : "ref.db"));
    const auto last = store.last_active_trial();
    ASSERT_TRUE(last);
    auto recs = store.load(last->trial, store.axes(), true);
    std::vector<Eigen::VectorXd> measured;
    for (std::size_t a = 0; a < recs.size(); ++a) {
      recs[a].measured *= 0.5;
      measured.push_back(recs[a].measured);
      recs[a].applied_from = a == 1 ? last->trial : 0;  // joint2's applied input by reference
    }
    store.begin();
    if (ahead) {
      store.record_measured(measured);
      store.record_signals(0, recs[0]);  // joint1 and joint3 written ahead, joint2 by record()
      store.record_signals(2, recs[2]);
      // As an update does: the signals written ahead are given back before record().
      for (const std::size_t a : {0u, 2u}) {
        recs[a].measured = Eigen::VectorXd();
        recs[a].applied = Eigen::VectorXd();
        recs[a].next.u = Eigen::VectorXd();
        recs[a].next.z_hat = Eigen::VectorXd();
      }
    }
    const auto trial = store.record(last->iteration + 1, app::hash_signals(measured), true, recs);
    store.commit();
    loaded.push_back(store.load(trial, store.axes(), true));
  }
  ASSERT_EQ(loaded[0].size(), 3u);
  ASSERT_TRUE(loaded[0][2].clipped) << "joint3 must have a clipped output to store";
  ASSERT_GT(loaded[0][1].next.z_hat.size(), 0);
  for (std::size_t a = 0; a < 3; ++a) {
    const app::AxisRecord &x = loaded[0][a], &y = loaded[1][a];
    EXPECT_TRUE(bit_equal(x.measured, y.measured)) << a;
    EXPECT_TRUE(bit_equal(x.applied, y.applied)) << a;
    EXPECT_TRUE(bit_equal(x.next.u, y.next.u)) << a;
    EXPECT_TRUE(bit_equal(x.next.z_hat, y.next.z_hat)) << a;
    EXPECT_TRUE(bit_equal(x.output, y.output)) << a;
    EXPECT_EQ(x.applied_from, y.applied_from) << a;
    EXPECT_EQ(x.clipped, y.clipped) << a;
    EXPECT_EQ(x.report.norm_2, y.report.norm_2) << a;
  }
}

// An update reads the rows first and each axis's state signals just before it learns it: the
// same records as load(), bit for bit, and a state is read once.
TEST(StoreLoad, RowsThenEachAxisStateAreTheRecordsLoadGives) {
  ShmDir dir;
  make_store(dir, 3);
  app::Store store(dir / "s.db");
  const auto last = store.last_active_trial();
  ASSERT_TRUE(last);
  const auto whole = store.load(last->trial, store.axes(), false);
  auto rows = store.load_rows(last->trial, store.axes());
  ASSERT_EQ(rows.size(), whole.size());
  for (std::size_t a = 0; a < rows.size(); ++a) {
    EXPECT_TRUE(rows[a].state_pending) << a;
    EXPECT_EQ(rows[a].next.u.size(), 0) << a << ": no signal is read with the rows";
    store.load_state(*last, static_cast<int>(a), rows[a]);
    EXPECT_FALSE(rows[a].state_pending) << a;
    EXPECT_TRUE(bit_equal(rows[a].next.u, whole[a].next.u)) << a;
    EXPECT_TRUE(bit_equal(rows[a].next.z_hat, whole[a].next.z_hat)) << a;
    EXPECT_TRUE(bit_equal(rows[a].output, whole[a].output)) << a;
    EXPECT_EQ(rows[a].next.p, whole[a].next.p) << a;
    EXPECT_EQ(rows[a].next.iteration, whole[a].next.iteration) << a;
    EXPECT_EQ(rows[a].clipped, whole[a].clipped) << a;
    EXPECT_EQ(rows[a].report.norm_2, whole[a].report.norm_2) << a;
    EXPECT_EQ(rows[a].applied_from, whole[a].applied_from) << a;
  }
  try {
    store.load_state(*last, 0, rows[0]);
    ADD_FAILURE() << "a second load_state() must refuse";
  } catch (const app::Failure& e) {
    EXPECT_NE(std::string(e.what()).find("its learning state is loaded already"), std::string::npos)
        << e.what();
  }
}

// A record whose applied input disagrees with the signals written ahead (stored there, by
// reference here) would be read back as damage: refused before any row is written.
TEST(StoreWriteAhead, ARecordThatDisagreesWithTheSignalsWrittenAheadIsRefused) {
  ShmDir dir;
  make_store(dir, 2);
  const std::string before = bytes_of(dir / "s.db");
  {
    app::Store store(dir / "s.db");
    const auto last = store.last_active_trial();
    auto recs = store.load(last->trial, store.axes(), true);
    std::vector<Eigen::VectorXd> measured;
    for (auto& r : recs) {
      r.measured *= 0.5;
      r.applied_from = 0;
      measured.push_back(r.measured);
    }
    store.begin();
    store.record_measured(measured);
    store.record_signals(1, recs[1]);
    recs[1].applied_from = last->trial;
    try {
      store.record(last->iteration + 1, app::hash_signals(measured), true, recs);
      ADD_FAILURE() << "record() must refuse";
    } catch (const app::Failure& e) {
      EXPECT_EQ(std::string(e.what()),
                (dir / "s.db").string() +
                    ": axis joint2: the signals were written with the applied input stored, the "
                    "record has it by reference; nothing recorded");
    }
    store.rollback_transaction();
  }
  EXPECT_TRUE(bytes_of(dir / "s.db") == before) << "the store must be unchanged";
}

}  // namespace
}  // namespace ilc::test
