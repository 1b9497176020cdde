// What a user, a script or a second process may do to the tool without losing the history or
// sending a bad correction to a machine: the output rules of --out, the per-store lock, a
// duplicate with another --applied, non-finite results, unstable models, axis names that cannot
// be CSV headers, strict numbers, escaped messages, and `ilc experiment` run as a separate
// executable.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <regex>

#include "numbers.hpp"
#include "tool.hpp"

namespace ilc::test {
namespace {

constexpr int n = 20;

const char* job_yaml = R"(samples: 20
axes:
  - name: x
    reference: ref.csv
    model: {num: [0.0, 0.2], den: [1.0, -0.8]}
    zeta: 500
)";

std::string ramp_csv(double scale) {
  Eigen::VectorXd v(n);
  for (int t = 0; t < n; ++t) v[t] = scale * (t + 1);
  return csv({"x"}, {v});
}

/// A store with one recorded trial: job.yaml, ref.csv, s.db, u0.csv, y.csv (trial 0), u.csv.
void make_store(const ScratchDir& dir) {
  write_text(dir / "job.yaml", job_yaml);
  write_text(dir / "ref.csv", ramp_csv(0.01));
  auto r = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  write_text(dir / "y.csv", ramp_csv(0.5));
  r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
}

/// The iterations of the active trials, from history --json.
std::vector<long> active_iterations(const fs::path& dir) {
  auto r = run_ilc({"history", "--store", "s.db", "--json"}, dir);
  EXPECT_EQ(r.status, 0) << r.err;
  std::vector<long> out;
  std::regex re("\"iteration\": (\\d+)");
  for (auto it = std::sregex_iterator(r.out.begin(), r.out.end(), re); it != std::sregex_iterator();
       ++it)
    out.push_back(std::stol((*it)[1]));
  return out;
}

/// u_{k+1} of the last active trial as the store holds it (u0 when there is none).
Eigen::VectorXd expected_output(const ScratchDir& dir) {
  const auto its = active_iterations(dir.path());
  if (its.empty()) return read_csv(dir / "u0.csv", {"x"}, n)[0];
  auto r = run_ilc(
      {"export", "--store", "s.db", "--iteration", std::to_string(its.back()), "--out", "exp"},
      dir.path());
  EXPECT_EQ(r.status, 0) << r.err;
  return read_csv(dir / "exp" / "u_next.csv", {"x"}, n)[0];
}

void expect_one_error_line(const Result& r) {
  EXPECT_EQ(r.err.rfind("ilc: error: ", 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

// ---- --out never destroys data -------------------------------------------------------------

struct OutCase {
  std::string name;
  std::string out;     // the --out argument
  std::string expect;  // a substring of the message
};

void PrintTo(const OutCase& c, std::ostream* os) { *os << c.name; }

class OutputRefused : public ::testing::TestWithParam<OutCase> {};

TEST_P(OutputRefused, UpdateRefusesWithStatus2AndRecordsNothing) {
  const OutCase& c = GetParam();
  ScratchDir dir;
  make_store(dir);
  ::mkfifo((dir / "fifo").c_str(), 0644);
  fs::create_directory(dir / "adir");
  fs::create_symlink("s.db", dir / "link-to-store");
  fs::create_symlink("ref.csv", dir / "link-to-ref");
  {
    // Another SQLite database (not an ilc store).
    write_text(dir / "other.db", std::string("SQLite format 3\0", 16) + std::string(100, 'x'));
  }
  write_text(dir / "y2.csv", ramp_csv(0.25));
  write_text(dir / "a.csv", ramp_csv(0.0));
  const std::string store_before = read_text(dir / "s.db");
  const std::string other_before = read_text(dir / "other.db");
  const std::string ref_before = read_text(dir / "ref.csv");
  auto r = run_ilc(
      {"update", "--store", "s.db", "--measured", "y2.csv", "--applied", "a.csv", "--out", c.out},
      dir.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
  expect_one_error_line(r);
  EXPECT_EQ(read_text(dir / "s.db"), store_before) << "nothing may be recorded";
  EXPECT_EQ(read_text(dir / "other.db"), other_before);
  EXPECT_EQ(read_text(dir / "ref.csv"), ref_before);
  EXPECT_TRUE(fs::is_symlink(dir / "link-to-store"));
  EXPECT_EQ(active_iterations(dir.path()), (std::vector<long>{0}));
}

INSTANTIATE_TEST_SUITE_P(
    Table, OutputRefused,
    ::testing::Values(
        OutCase{"TheStore", "s.db", "--out s.db: is an SQLite database"},
        OutCase{"TheStoreThroughASymlink", "link-to-store", "is an SQLite database"},
        OutCase{"TheStoreByAnotherPath", "./adir/../s.db", "is an SQLite database"},
        OutCase{"AnotherSqliteDatabase", "other.db", "--out other.db: is an SQLite database"},
        OutCase{"TheMeasuredFile", "y2.csv", "--out y2.csv: is the measured file (--measured)"},
        OutCase{"TheAppliedFile", "a.csv", "--out a.csv: is the applied-input file (--applied)"},
        OutCase{"TheReference", "ref.csv", "--out ref.csv: is the reference file of axis x"},
        OutCase{"TheReferenceThroughASymlink", "link-to-ref", "is the reference file of axis x"},
        OutCase{"TheLockFile", "s.db.lock", "is the store's lock file"},
        // make_store's update left the zero-length journal (journal_mode=TRUNCATE): an output
        // written there is deleted by the next command that opens the store (a hot journal
        // without a header). The WAL files do not exist: refused by name.
        OutCase{"TheJournal", "s.db-journal",
                "--out s.db-journal: is the store's rollback journal"},
        OutCase{"TheWriteAheadLog", "s.db-wal", "--out s.db-wal: is the store's write-ahead log"},
        OutCase{"TheSharedMemoryIndex", "s.db-shm", "is the store's shared-memory index"},
        OutCase{"ACharacterDevice", "/dev/null", "--out /dev/null: is a character device"},
        OutCase{"AFifo", "fifo", "--out fifo: is a FIFO"},
        OutCase{"ADirectory", "adir", "--out adir: is a directory"},
        OutCase{"ADirectoryWithSlash", "adir/", "is a directory"},
        OutCase{"EmptyPath", "", "--out '': empty path, expected a file name"},
        OutCase{"MissingDirectory", "nodir/u.csv", "directory nodir does not exist"},
        OutCase{"NameTooLongForItsTemporary", std::string(250, 'u'),
                ": the file name is 250 bytes long, expected at most 243"}),
    [](const ::testing::TestParamInfo<OutCase>& info) { return info.param.name; });

TEST(Output, InitAndRollbackNeverReplaceTheStore) {
  ScratchDir dir;
  make_store(dir);
  const std::string before = read_text(dir / "s.db");
  auto r = run_ilc({"rollback", "--store", "s.db", "--to", "-1", "--out", "s.db"}, dir.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("--out s.db: is an SQLite database"), std::string::npos) << r.err;
  EXPECT_EQ(read_text(dir / "s.db"), before) << "the rollback must not be recorded";
  // init: --out naming the store it is about to create, or the job file.
  r = run_ilc({"init", "job.yaml", "--store", "new.db", "--out", "new.db"}, dir.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("--out new.db: is the store (--store)"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "new.db"));
  r = run_ilc({"init", "job.yaml", "--store", "new.db", "--out", "new.db-journal"}, dir.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("--out new.db-journal: is the store's rollback journal"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir / "new.db"));
  r = run_ilc({"init", "job.yaml", "--store", "new.db", "--out", "job.yaml"}, dir.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("--out job.yaml: is the job file"), std::string::npos) << r.err;
  r = run_ilc({"init", "job.yaml", "--store", "new.db", "--out", "ref.csv"}, dir.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("is the reference file of axis x"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "new.db"));
  EXPECT_EQ(read_text(dir / "job.yaml"), job_yaml);
}

TEST(Output, UnwritableDirectoryIsRefusedBeforeAnythingIsRecorded) {
  // Root writes into any directory, so the update runs as the unprivileged user nobody (when
  // the test runs as root): the store, its directory and the measured file are theirs to use,
  // the output directory ro is not.
  ScratchDir dir;
  make_store(dir);
  write_text(dir / "y2.csv", ramp_csv(0.25));
  fs::create_directory(dir / "ro");
  fs::create_directory(dir / "logs");
  fs::permissions(dir.path(), fs::perms::all);
  fs::permissions(dir / "logs", fs::perms::all);
  for (const auto& entry : fs::directory_iterator(dir.path()))
    if (entry.is_regular_file())
      fs::permissions(entry.path(), fs::perms::owner_read | fs::perms::owner_write |
                                        fs::perms::group_read | fs::perms::group_write |
                                        fs::perms::others_read | fs::perms::others_write);
  fs::permissions(dir / "ro", fs::perms::owner_read | fs::perms::owner_exec |
                                  fs::perms::group_read | fs::perms::group_exec |
                                  fs::perms::others_read | fs::perms::others_exec);
  const std::string before = read_text(dir / "s.db");
  auto r = run_ilc_unprivileged(
      {"update", "--store", "s.db", "--measured", "y2.csv", "--out", "ro/u.csv"}, dir.path(),
      dir / "logs");
  fs::permissions(dir / "ro", fs::perms::owner_all);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("directory ro is not writable"), std::string::npos) << r.err;
  EXPECT_EQ(read_text(dir / "s.db"), before);
  // The same update with a writable output directory goes through as that user: the refusal
  // above was the directory's, not the user's.
  r = run_ilc_unprivileged(
      {"update", "--store", "s.db", "--measured", "y2.csv", "--out", "logs/u.csv"}, dir.path(),
      dir / "logs");
  EXPECT_EQ(r.status, 0) << r.err;
}

TEST(Output, ASymlinkIsWrittenThroughAndStaysALink) {
  ScratchDir dir;
  make_store(dir);
  fs::create_directory(dir / "controller");
  write_text(dir / "controller" / "u.csv", "old\n");
  fs::create_symlink("controller/u.csv", dir / "u-link.csv");
  write_text(dir / "y2.csv", ramp_csv(0.25));
  auto r = run_ilc({"update", "--store", "s.db", "--measured", "y2.csv", "--out", "u-link.csv"},
                   dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(dir / "u-link.csv")) << "the link must stay a link";
  EXPECT_EQ(fs::read_symlink(dir / "u-link.csv"), fs::path("controller/u.csv"));
  EXPECT_TRUE(bit_equal(read_csv(dir / "controller" / "u.csv", {"x"}, n)[0], expected_output(dir)));
  // No temporary file left beside the link or the target.
  for (const auto& d : {dir.path(), dir / "controller"})
    for (const auto& e : fs::directory_iterator(d))
      EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  // A dangling link: its target is created.
  fs::create_symlink("controller/new.csv", dir / "dangling.csv");
  write_text(dir / "y3.csv", ramp_csv(0.125));
  r = run_ilc({"update", "--store", "s.db", "--measured", "y3.csv", "--out", "dangling.csv"},
              dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(dir / "dangling.csv"));
  EXPECT_TRUE(
      bit_equal(read_csv(dir / "controller" / "new.csv", {"x"}, n)[0], expected_output(dir)));
}

// ---- the lock ------------------------------------------------------------------------------

/// Holds the store's lock from this (test) process, as another ilc would.
class HeldLock {
 public:
  explicit HeldLock(const fs::path& lock_file) {
    fd_ = ::open(lock_file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    EXPECT_GE(fd_, 0);
    struct flock fl {};
    fl.l_type = F_WRLCK;
    fl.l_whence = SEEK_SET;
    EXPECT_EQ(::fcntl(fd_, F_SETLK, &fl), 0);
  }
  ~HeldLock() { release(); }
  void release() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
};

TEST(Lock, AnUpdateWaitsForTheHolderSaysSoAndThenRuns) {
  ScratchDir dir;
  make_store(dir);
  write_text(dir / "y2.csv", ramp_csv(0.25));
  HeldLock held(dir / "s.db.lock");
  Started update({"update", "--store", "s.db", "--measured", "y2.csv", "--out", "u.csv"},
                 dir.path(), "u");
  // It says that it waits, and for whom (the whole line: it may be read while it is written).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (update.err_so_far().find("is changing it\n") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const std::string waiting = update.err_so_far();
  EXPECT_NE(waiting.find("ilc: note: waiting for s.db: another process (pid " +
                         std::to_string(::getpid()) + ")"),
            std::string::npos)
      << waiting;
  EXPECT_EQ(active_iterations(dir.path()), (std::vector<long>{0}))
      << "nothing recorded while waiting";
  held.release();
  auto r = update.wait();
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(active_iterations(dir.path()), (std::vector<long>{0, 1}));
  EXPECT_TRUE(bit_equal(read_csv(dir / "u.csv", {"x"}, n)[0], expected_output(dir)));
}

TEST(Lock, ABoundedWaitFailsWithStatus1NamingTheStoreAndTheHolder) {
  ScratchDir dir;
  make_store(dir);
  write_text(dir / "y2.csv", ramp_csv(0.25));
  const std::string before = read_text(dir / "s.db");
  const std::string u_before = read_text(dir / "u.csv");
  HeldLock held(dir / "s.db.lock");
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"update", "--store", "s.db", "--measured", "y2.csv", "--out",
                                 "u.csv"},
        std::vector<std::string>{"rollback", "--store", "s.db", "--to", "-1", "--out", "u.csv"},
        std::vector<std::string>{"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}}) {
    auto r = run_ilc(args, dir.path(), {"ILC_LOCK_TIMEOUT=0.2"});
    EXPECT_EQ(r.status, 1) << args[0] << ": " << r.err;
    EXPECT_NE(r.err.find("ilc: error: s.db: locked by another process (pid " +
                         std::to_string(::getpid()) + ") for 0.2 s"),
              std::string::npos)
        << args[0] << ": " << r.err;
    EXPECT_EQ(read_text(dir / "s.db"), before) << args[0];
    EXPECT_EQ(read_text(dir / "u.csv"), u_before) << args[0];
  }
}

TEST(Lock, ConcurrentUpdatesAndRollbacksLeaveTheOutputOfTheLastRecordedTrial) {
  ScratchDir dir;
  make_store(dir);
  for (int round = 0; round < 6; ++round) {
    write_text(dir / "ya.csv", ramp_csv(0.3 + round));
    write_text(dir / "yb.csv", ramp_csv(0.7 + round));
    const std::vector<std::string> a = {"update", "--store", "s.db", "--measured",
                                        "ya.csv", "--out",   "u.csv"};
    const std::vector<std::string> b =
        round % 2
            ? std::vector<std::string>{"rollback", "--store", "s.db", "--to", "0", "--out", "u.csv"}
            : std::vector<std::string>{"update", "--store", "s.db", "--measured",
                                       "yb.csv", "--out",   "u.csv"};
    Started pa(a, dir.path(), "a"), pb(b, dir.path(), "b");
    auto ra = pa.wait(), rb = pb.wait();
    EXPECT_EQ(ra.status, 0) << ra.err;
    EXPECT_EQ(rb.status, 0) << rb.err;
    EXPECT_TRUE(bit_equal(read_csv(dir / "u.csv", {"x"}, n)[0], expected_output(dir)))
        << "round " << round;
  }
}

// ---- duplicates ----------------------------------------------------------------------------

TEST(Duplicate, TheSameDataWithAnotherAppliedInputIsRefused) {
  ScratchDir dir;
  make_store(dir);
  write_text(dir / "a.csv", ramp_csv(0.001));  // not the u0 = 0 that trial 0 recorded
  const std::string before = read_text(dir / "s.db");
  const std::string u_before = read_text(dir / "u.csv");
  auto r = run_ilc(
      {"update", "--store", "s.db", "--measured", "y.csv", "--applied", "a.csv", "--out", "u.csv"},
      dir.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("ilc: error: a.csv: axis x: differs from the input recorded for trial 0"),
            std::string::npos)
      << r.err;
  expect_one_error_line(r);
  EXPECT_EQ(read_text(dir / "s.db"), before);
  EXPECT_EQ(read_text(dir / "u.csv"), u_before);
  // The same --applied as recorded (u0, as init wrote it): the usual "recorded already".
  write_text(dir / "a0.csv", read_text(dir / "u0.csv"));
  r = run_ilc(
      {"update", "--store", "s.db", "--measured", "y.csv", "--applied", "a0.csv", "--out", "u.csv"},
      dir.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("recorded already"), std::string::npos) << r.err;
}

// ---- never a non-finite u ------------------------------------------------------------------

TEST(Finite, HugeMeasuredValuesAreRefusedWithStatus1AndNothingRecorded) {
  for (const char* huge : {"1.7e308", "-1.7e308", "1e155"}) {
    ScratchDir dir;
    make_store(dir);
    std::string y = "x\n";
    for (int t = 0; t < n; ++t) y += t == 7 ? std::string(huge) + "\n" : "0.5\n";
    write_text(dir / "y2.csv", y);
    const std::string before = read_text(dir / "s.db");
    const std::string u_before = read_text(dir / "u.csv");
    auto r = run_ilc({"update", "--store", "s.db", "--measured", "y2.csv", "--out", "u.csv"},
                     dir.path());
    EXPECT_EQ(r.status, 1) << huge << ": " << r.err;
    EXPECT_NE(r.err.find("ilc: error: axis x: the learning step gave a non-finite"),
              std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("at sample 7 of y2.csv"), std::string::npos) << r.err;
    expect_one_error_line(r);
    EXPECT_EQ(read_text(dir / "s.db"), before) << huge;
    EXPECT_EQ(read_text(dir / "u.csv"), u_before) << huge;
    // The store stays usable: the next good update records trial 1.
    write_text(dir / "y3.csv", ramp_csv(0.25));
    r = run_ilc({"update", "--store", "s.db", "--measured", "y3.csv", "--out", "u.csv"},
                dir.path());
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("recorded trial 1"), std::string::npos) << r.out;
  }
}

TEST(Finite, InitRefusesAnUnstableModelNamingThePole) {
  struct Model {
    const char* den;
    const char* expect;
  };
  // Poles: 1.25; 1 (an integrator, on the circle); 0.5 +- 1i (|p| = 1.118...); -1.1 and 0.5.
  for (const Model& m :
       {Model{"[1.0, -1.25]", "pole 1.25 (|pole| 1.25)"}, Model{"[1.0, -1.0]", "pole 1 (|pole| 1)"},
        Model{"[1.0, -1.0, 1.25]", "pole 0.5+1i (|pole| 1.118033988749895)"},
        Model{"[1.0, 0.6, -0.55]", "pole -1.1"}}) {
    ScratchDir dir;
    write_text(dir / "job.yaml",
               std::string("samples: 10\naxes:\n  - name: x\n    model: {num: [0.0, 1.0], den: ") +
                   m.den + "}\n");
    auto r = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path());
    EXPECT_EQ(r.status, 2) << m.den << ": " << r.err;
    EXPECT_NE(r.err.find("ilc: error: job.yaml:4: axes[0].model.den: " + std::string(m.expect)),
              std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("is on or outside the unit circle"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "s.db"));
    EXPECT_FALSE(fs::exists(dir / "u0.csv"));
  }
  // Stable models with poles near the circle and at 0 pass.
  for (const char* den : {"[1.0, -0.999]", "[1.0, -1.0, 0.9]", "[1.0, 0.0, 0.0]"}) {
    ScratchDir dir;
    write_text(dir / "job.yaml",
               std::string("samples: 10\naxes:\n  - name: x\n    model: {num: [0.0, 1.0], den: ") +
                   den + "}\n");
    auto r = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path());
    EXPECT_EQ(r.status, 0) << den << ": " << r.err;
  }
}

TEST(Finite, DesignRefusesResultsThatOverflow) {
  ScratchDir dir;
  auto r = run_ilc({"design", "--r-n", "1e308", "--r-delta-d", "1e-308"}, dir.path());
  EXPECT_EQ(r.status, 2) << r.out << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find("p_inf is inf, expected inputs whose result is a finite number"),
            std::string::npos)
      << r.err;
  r = run_ilc({"design", "--r-n", "1.7e308", "--kappa-inf", "0.9", "--json"}, dir.path());
  EXPECT_EQ(r.status, 2) << r.out << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find("r_delta_d is inf"), std::string::npos) << r.err;
  // Ranges come from the library, prefixed with the options.
  r = run_ilc({"design", "--r-n", "-1", "--r-delta-d", "1e-6"}, dir.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(
      r.err,
      "ilc: error: design (--r-n -1 --r-delta-d 1e-06): r_n -1 must be a finite variance > 0\n");
}

TEST(Finite, TheBoundsHoldExactlyInDoubleOnEverySample) {
  // Applied inputs like 0.1, whose sum with du_max rounds up (0.1 + 0.2 = 0.30000000000000004),
  // and a large error: every sample of u_{k+1} lands on a bound and must satisfy it as a
  // controller checks it, |u - applied| <= du_max and |u| <= u_max in double.
  constexpr int m = 40;
  const double du_max = 0.2, u_max = 0.45;
  for (double sign : {1.0, -1.0}) {
    ScratchDir dir;
    write_text(dir / "job.yaml",
               "samples: 40\naxes:\n  - name: x\n    model: {num: [0.0, 0.1], den: [1.0, -0.9]}\n"
               "    zeta: 1000\n    u_max: 0.45\n    du_max: 0.2\n");
    ASSERT_EQ(
        run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path()).status, 0);
    Eigen::VectorXd applied(m), y = Eigen::VectorXd::Constant(m, 50.0 * sign);
    for (int t = 0; t < m; ++t) applied[t] = 0.1 * (t % 5) - 0.2 + (t % 3) * 1e-17;
    write_text(dir / "a.csv", csv({"x"}, {applied}));
    write_text(dir / "y.csv", csv({"x"}, {y}));
    auto r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--applied", "a.csv",
                      "--out", "u.csv"},
                     dir.path());
    ASSERT_EQ(r.status, 0) << r.err;
    const Eigen::VectorXd u = read_csv(dir / "u.csv", {"x"}, m)[0];
    int on_a_bound = 0;
    for (int t = 0; t < m; ++t) {
      EXPECT_LE(std::abs(u[t] - applied[t]), du_max) << "sample " << t;
      EXPECT_LE(std::abs(u[t]), u_max) << "sample " << t;
      on_a_bound += std::abs(u[t] - applied[t]) > 0.19 || std::abs(u[t]) > 0.44;
    }
    EXPECT_GT(on_a_bound, m / 2) << "the case must exercise the bounds";
  }
}

TEST(Finite, TheWatchdogRefusesUnderDivergePolicyRefuse) {
  // u_{k+1} = u_k + 1.5 y_k with a plant y = 1 + u: |z| grows by a factor > 1.01 every trial.
  ScratchDir dir;
  write_text(
      dir / "job.yaml",
      "samples: 20\naxes:\n  - name: a\n    algorithm: traditional\n"
      "    l_filter: {gain: -1.5, shift: 0}\n    diverge_after: 2\n    diverge_policy: refuse\n");
  ASSERT_EQ(run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u.csv"}, dir.path()).status,
            0);
  for (int k = 0;; ++k) {
    ASSERT_LT(k, 4) << "the watchdog never refused";
    const Eigen::VectorXd u = read_csv(dir / "u.csv", {"a"}, 20)[0];
    write_text(dir / "y.csv", csv({"a"}, {Eigen::VectorXd(u.array() + 1.0)}));
    const std::string store_before = read_text(dir / "s.db"), u_before = read_text(dir / "u.csv");
    auto r =
        run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv"}, dir.path());
    if (r.status == 0) continue;
    EXPECT_EQ(k, 2) << "trials 1 and 2 grew; trial 2 is the second growth";
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("ilc: error: axis a: |z|_2 has grown for 2 consecutive trials"),
              std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("refused under diverge_policy: refuse"), std::string::npos) << r.err;
    EXPECT_EQ(read_text(dir / "s.db"), store_before);
    EXPECT_EQ(read_text(dir / "u.csv"), u_before);
    break;
  }
  write_text(dir / "bad.yaml",
             "samples: 4\naxes:\n  - name: a\n    algorithm: traditional\n"
             "    l_filter: {gain: 1}\n    diverge_policy: stop\n");
  auto r = run_ilc({"init", "bad.yaml", "--store", "b.db", "--out", "b.csv"}, dir.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(
      r.err.find(
          "bad.yaml:6: axes[0].diverge_policy: unknown policy 'stop', expected warn or refuse"),
      std::string::npos)
      << r.err;
}

// ---- axis names ----------------------------------------------------------------------------

TEST(Names, NamesThatCannotBeACsvHeaderAreRefusedAtInit) {
  struct Name {
    std::string yaml;    // as written in the job
    std::string reason;  // in the message
  };
  const std::vector<Name> names = {
      {"nan", "reads as a number"},
      {"'1'", "reads as a number"},
      {"'-0'", "reads as a number"},
      {"'1e5'", "reads as a number"},
      {"inf", "reads as a number"},
      {"' a'", "holds a space"},
      {"'a '", "holds a space"},
      {"\"\\uFEFFa\"", "byte order mark"},
      {"'a,b'", "holds a comma"},
      {"'a\"b'", "holds a quote"},
      {"\"a\\tb\"", "control character"},
      {"\"a\\x01\"", "control character"},
      {"''", "is empty"},
      {"time", "'time'"},
  };
  for (const auto& nm : names) {
    ScratchDir dir;
    write_text(dir / "job.yaml", "samples: 4\naxes:\n  - name: " + nm.yaml +
                                     "\n    algorithm: traditional\n    l_filter: {gain: 0.5}\n");
    auto r = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path());
    EXPECT_EQ(r.status, 2) << nm.yaml << ": " << r.err;
    EXPECT_NE(r.err.find("job.yaml:3: axes[0].name: "), std::string::npos)
        << nm.yaml << ": " << r.err;
    EXPECT_NE(r.err.find(nm.reason), std::string::npos) << nm.yaml << ": " << r.err;
    expect_one_error_line(r);
    EXPECT_FALSE(fs::exists(dir / "s.db")) << nm.yaml;
  }
}

// ---- strict numbers ------------------------------------------------------------------------

TEST(StrictNumbers, QuotedNumbersAndASecondDocumentAreErrors) {
  struct JobCase {
    std::string job;
    std::string expect;
  };
  const std::string tail = "axes:\n  - name: x\n    model: {num: [0.0, 1.0], den: [1.0, -0.5]}\n";
  for (const auto& c : std::vector<JobCase>{
           {"samples: \"500\"\n" + tail,
            "job.yaml:1: samples: got the quoted text '500', expected an integer"},
           {"samples: '5'\n" + tail, "job.yaml:1: samples: got the quoted text '5'"},
           {"samples: 5\n" + tail + "    zeta: \"10\"\n",
            "job.yaml:5: axes[0].zeta: got the quoted text '10', expected a number"},
           {"samples: 5\n" + tail + "---\nsamples: 6\n",
            "job.yaml:6: a second YAML document, expected one job per file"},
           // yaml-cpp 0.7's LoadAll never returns on this (found by fuzz_job).
           {", a\nb: c: {d\n" + tail,
            "job.yaml:1:1: YAML syntax error: content the parser cannot place at the start"},
           {"samples: 5\nsample_time: 0.1\ntime_column: \"true\"\n" + tail,
            "job.yaml:3: time_column: got the quoted text 'true', expected true or false"},
       }) {
    ScratchDir dir;
    write_text(dir / "job.yaml", c.job);
    auto r = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path());
    EXPECT_EQ(r.status, 2) << c.job << r.err;
    EXPECT_NE(r.err.find("ilc: error: " + c.expect), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "s.db"));
  }
}

TEST(StrictNumbers, OptionsAreDecimalAndInRange) {
  ScratchDir dir;
  make_store(dir);
  const std::string before = read_text(dir / "s.db");
  for (const auto& [args, expect] : std::vector<std::pair<std::vector<std::string>, std::string>>{
           {{"rollback", "--store", "s.db", "--to", "0x1"}, "--to '0x1': not a decimal integer"},
           {{"rollback", "--store", "s.db", "--to", "99999999999999999999"},
            "--to '99999999999999999999': not a decimal integer in range"},
           {{"rollback", "--store", "s.db", "--to", "1e0"}, "--to '1e0': not a decimal integer"},
           {{"rollback", "--store", "s.db", "--to", "+-1"}, "--to '+-1'"},
           {{"export", "--store", "s.db", "--iteration", "0b0", "--out", "e"}, "--iteration '0b0'"},
           {{"design", "--r-n", "0x1p-3", "--r-delta-d", "1e-6"},
            "--r-n '0x1p-3': not a decimal number"},
       }) {
    auto r = run_ilc(args, dir.path());
    EXPECT_EQ(r.status, 2) << args[3] << ": " << r.err;
    EXPECT_NE(r.err.find("ilc: error: " + expect), std::string::npos) << r.err;
  }
  EXPECT_EQ(read_text(dir / "s.db"), before);
}

TEST(StrictNumbers, CsvPlusMinusIsNotANumber) {
  ScratchDir dir;
  make_store(dir);
  std::string y = "x\n";
  for (int t = 0; t < n; ++t) y += t == 3 ? "+-0.001\n" : "0.5\n";
  write_text(dir / "y2.csv", y);
  auto r =
      run_ilc({"update", "--store", "s.db", "--measured", "y2.csv", "--out", "u2.csv"}, dir.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("y2.csv:5:1: '+-0.001' is not a number"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "u2.csv"));
  EXPECT_EQ(app::parse_number("+-0.001"), std::nullopt);
  EXPECT_EQ(app::parse_number("++1"), std::nullopt);
  EXPECT_EQ(app::parse_number("+1"), 1.0);
  EXPECT_EQ(app::parse_number("-1"), -1.0);
  EXPECT_EQ(app::parse_integer("+-1"), std::nullopt);
  EXPECT_EQ(app::parse_integer("0x1"), std::nullopt);
  EXPECT_EQ(app::parse_integer("-12"), -12);
}

// ---- messages ------------------------------------------------------------------------------

TEST(Messages, ControlBytesFromAFileAreEscaped) {
  ScratchDir dir;
  make_store(dir);
  std::string y = "x\n";
  for (int t = 0; t < n; ++t) y += t == 2 ? std::string("0.5\0\x1b[2J", 8) + "\n" : "0.5\n";
  write_text(dir / "y2.csv", y);
  auto r =
      run_ilc({"update", "--store", "s.db", "--measured", "y2.csv", "--out", "u2.csv"}, dir.path());
  EXPECT_EQ(r.status, 2) << r.err;
  expect_one_error_line(r);
  EXPECT_NE(r.err.find("y2.csv:4:1: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("\\x00\\x1b[2J"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\0'), std::string::npos) << "a raw NUL reached stderr";
  EXPECT_EQ(r.err.find('\x1b'), std::string::npos) << "a raw escape reached stderr";
  EXPECT_EQ(app::escape_for_message(std::string("a\0b\nc\x7f", 6)), "a\\x00b\\x0ac\\x7f");
  EXPECT_EQ(app::escape_for_message("joint1 \xc3\xa4"), "joint1 \xc3\xa4");
}

// ---- ilc experiment ------------------------------------------------------------------------

/// A copy of the Release ilc in its own directory (so that only the test's fake ilc-experiment
/// can be found next to it or on PATH).
fs::path copy_of_ilc(const fs::path& dir) {
  fs::create_directories(dir);
  fs::copy_file(ILC_EXE, dir / "ilc");
  return dir / "ilc";
}

void fake_experiment(const fs::path& path, const std::string& log) {
  write_text(
      path, "#!/bin/sh\nfor a in \"$@\"; do printf '%s\\n' \"$a\"; done > '" + log + "'\nexit 7\n");
  fs::permissions(path, fs::perms::owner_all | fs::perms::group_read | fs::perms::others_read);
}

TEST(Experiment, RunsIlcExperimentNextToIlcThenOnPathWithTheSameArguments) {
  ScratchDir dir;
  const fs::path ilc = copy_of_ilc(dir / "bin");
  fs::create_directories(dir / "path");
  fake_experiment(dir / "path" / "ilc-experiment", (dir / "path.log").string());
  const std::string path_env = "PATH=" + (dir / "path").string() + ":/usr/bin:/bin";
  auto r = run_ilc({"experiment", "--iterations", "3", "--out", "a dir"}, dir.path(), {path_env},
                   ilc.string());
  EXPECT_EQ(r.status, 7) << r.err;
  EXPECT_EQ(read_text(dir / "path.log"), "--iterations\n3\n--out\na dir\n");
  // One next to ilc wins over PATH.
  fake_experiment(dir / "bin" / "ilc-experiment", (dir / "next.log").string());
  r = run_ilc({"experiment", "--help"}, dir.path(), {path_env}, ilc.string());
  EXPECT_EQ(r.status, 7) << r.err;
  EXPECT_EQ(read_text(dir / "next.log"), "--help\n");
}

TEST(Experiment, WhenItIsMissingSaysHowToGetItWithStatus1) {
  ScratchDir dir;
  const fs::path ilc = copy_of_ilc(dir / "bin");
  auto r = run_ilc({"experiment"}, dir.path(), {"PATH=" + (dir / "empty").string()}, ilc.string());
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_EQ(r.err.rfind(
                "ilc: error: experiment: ilc-experiment not found next to this ilc or on PATH", 0),
            0u)
      << r.err;
  EXPECT_NE(r.err.find("-DILC_BUILD_ROBOT=ON"), std::string::npos) << r.err;
  expect_one_error_line(r);
}

}  // namespace
}  // namespace ilc::test
