// Every bad input the tool promises to catch: exit status 2, one line on stderr naming the
// file and line/column or key, the value and what was expected, and the store unchanged.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include "tool.hpp"

namespace ilc::test {
namespace {

const char* good_job = R"(samples: 5
sample_time: 0.01
axes:
  - name: joint1
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: adaptive
    zeta: 1000
    weight_filter: {order: 2, cutoff: 0.2}
    r_n: 5.0e-5
  - name: joint2
    algorithm: traditional
    l_filter: {gain: 0.9, shift: 1}
)";

const char* good_y = "joint1,joint2\n0.1,0.2\n0.3,0.4\n0.5,0.6\n0.7,0.8\n0.9,1.0\n";

struct Case {
  std::string name;
  std::string command;  // "update" (y.csv = file), "update_applied" (a.csv = file), "init" (job =
                        // file), "store" (s.db = file)
  std::string file;     // the contents of the bad file
  std::string expect;   // a substring of the message
};

std::string job_with(const std::string& from, const std::string& to) {
  std::string j = good_job;
  auto pos = j.find(from);
  if (pos == std::string::npos) throw std::runtime_error("job_with: no " + from);
  return j.replace(pos, from.size(), to);
}

const std::vector<Case>& cases() {
  static const std::vector<Case> c = {
      {"TooFewRows", "update", "joint1,joint2\n0.1,0.2\n0.3,0.4\n0.5,0.6\n0.7,0.8\n",
       "y.csv:5:1: 4 data rows, expected 5"},
      {"TooManyRows", "update", std::string(good_y) + "1,2\n",
       "y.csv:7:1: more than 5 data rows, expected exactly 5"},
      {"MissingColumn", "update", "joint1\n1\n2\n3\n4\n5\n", "y.csv:1:1: missing column 'joint2'"},
      {"UnknownColumn", "update", "joint1,joint2,joint3\n1,2,3\n1,2,3\n1,2,3\n1,2,3\n1,2,3\n",
       "y.csv:1:15: unknown column 'joint3', expected one of the job's axes (joint1, joint2)"},
      {"DuplicateColumn", "update", "joint1,joint1\n1,2\n1,2\n1,2\n1,2\n1,2\n",
       "y.csv:1:8: column 'joint1' appears twice"},
      {"NaN", "update", "joint1,joint2\n0.1,0.2\n0.3,nan\n0.5,0.6\n0.7,0.8\n0.9,1.0\n",
       "y.csv:3:5: value 'nan' is not finite, expected a finite number"},
      {"Inf", "update", "joint1,joint2\n0.1,0.2\n0.3,0.4\n-inf,0.6\n0.7,0.8\n0.9,1.0\n",
       "y.csv:4:1: value '-inf' is not finite"},
      {"Overflow", "update", "joint1,joint2\n0.1,0.2\n0.3,0.4\n1e999,0.6\n0.7,0.8\n0.9,1.0\n",
       "y.csv:4:1: value '1e999' is not finite"},
      {"NonNumeric", "update", "joint1,joint2\n0.1,0.2\n0.3,abc\n0.5,0.6\n0.7,0.8\n0.9,1.0\n",
       "y.csv:3:5: 'abc' is not a number, expected a decimal number"},
      {"TrailingGarbage", "update", "joint1,joint2\n0.1,0.2x\n0.3,0.4\n0.5,0.6\n0.7,0.8\n0.9,1.0\n",
       "y.csv:2:5: '0.2x' is not a number"},
      {"EmptyField", "update", "joint1,joint2\n0.1,\n0.3,0.4\n0.5,0.6\n0.7,0.8\n0.9,1.0\n",
       "y.csv:2:5: empty field, expected a number"},
      {"TooFewFields", "update", "joint1,joint2\n0.1\n0.3,0.4\n0.5,0.6\n0.7,0.8\n0.9,1.0\n",
       "y.csv:2:4: 1 fields, expected 2 as in the header"},
      {"TooManyFields", "update",
       "joint1,joint2\n0.1,0.2,0.3\n0.3,0.4\n0.5,0.6\n0.7,0.8\n0.9,1.0\n",
       "y.csv:2:9: more than 2 fields"},
      {"EmptyFile", "update", "",
       "y.csv:1:1: empty file, expected a header line naming the columns (joint1, joint2)"},
      {"MissingHeader", "update", "0.1,0.2\n0.3,0.4\n0.5,0.6\n0.7,0.8\n0.9,1.0\n",
       "y.csv:1:1: missing header: found the number '0.1'"},
      {"BlankLineInside", "update",
       "joint1,joint2\n0.1,0.2\n\n0.3,0.4\n0.5,0.6\n0.7,0.8\n0.9,1.0\n", "y.csv:3:1: blank line"},
      {"BadAppliedFile", "update_applied", "joint1,joint2\n0.1,0.2\n",
       "a.csv:2:1: 1 data rows, expected 5"},
      {"MissingMeasuredFile", "update_missing", "",
       "nope.csv: cannot open (No such file or directory)"},
      {"UnknownJobKey", "init", job_with("    zeta: 1000", "    zetta: 1000"),
       "job.yaml:7: axes[0].zetta: unknown key 'zetta' (did you mean 'zeta'?)"},
      {"UnknownTopKey", "init", job_with("sample_time: 0.01", "sampletime: 0.01"),
       "job.yaml:2: sampletime: unknown key 'sampletime' (did you mean 'sample_time'?)"},
      {"NegativeVariance", "init", job_with("r_n: 5.0e-5", "r_n: -5.0e-5"),
       "job.yaml:9: axes[0].r_n: value -5.0e-5 is out of range (r_n -5e-05 must be a finite "
       "variance > 0)"},
      {"CutoffAboveOne", "init", job_with("cutoff: 0.2", "cutoff: 1.3"),
       "job.yaml:8: axes[0].weight_filter.cutoff: value 1.3 is out of range (Butterworth cutoff "
       "1.3 must be in (0, 1) as a fraction of Nyquist)"},
      {"CutoffZero", "init", job_with("cutoff: 0.2", "cutoff: 0"),
       "axes[0].weight_filter.cutoff: value 0 is out of range"},
      {"TooFewSamples", "init", job_with("samples: 5", "samples: 1"),
       "job.yaml:1: samples: value 1 is out of range, expected an integer >= 2"},
      {"SamplesNotInteger", "init", job_with("samples: 5", "samples: five"),
       "job.yaml:1: samples: 'five' is not an integer"},
      {"NotANumber", "init", job_with("zeta: 1000", "zeta: lots"),
       "job.yaml:7: axes[0].zeta: 'lots' is not a number, expected a number"},
      {"UnknownAlgorithm", "init", job_with("algorithm: adaptive", "algorithm: adaptiv"),
       "job.yaml:6: axes[0].algorithm: unknown algorithm 'adaptiv', expected adaptive, fixed_gain, "
       "kalman, traditional, norm_optimal, gradient, inverse, pd or model_free"},
      {"UnknownBackend", "init", job_with("    zeta: 1000", "    zeta: 1000\n    backend: fast"),
       "axes[0].backend: unknown backend 'fast', expected auto, dense or structured"},
      {"MissingModel", "init", job_with("    model: {num: [0.0, 0.1], den: [1.0, -0.9]}\n", ""),
       "job.yaml:4: axes[0].model: missing key 'model'"},
      {"DuplicateAxis", "init", job_with("name: joint2", "name: joint1"),
       "job.yaml:10: axes[1].name: axis name 'joint1' used twice"},
      {"YamlSyntax", "init", "samples: [5\naxes: -\n", "job.yaml:"},
      {"EmptyJob", "init", "", "job.yaml:1: empty job file"},
      {"MissingReference", "init",
       job_with("    algorithm: adaptive", "    algorithm: adaptive\n    reference: nothere.csv"),
       "nothere.csv: cannot open"},
      // constraints: {u_min, u_max, du_max} (docs/job-file.md), apart from the safety clamp.
      {"ConstraintAboveTheClamp", "init",
       job_with("    r_n: 5.0e-5", "    r_n: 5.0e-5\n    u_max: 1\n    constraints: {u_max: 2}"),
       "job.yaml:11: axes[0].constraints.u_max: value 2 is outside the safety clamp u_max 1, "
       "expected constraints inside the clamp"},
      {"ConstraintBelowTheClamp", "init",
       job_with("    r_n: 5.0e-5", "    r_n: 5.0e-5\n    u_max: 1\n    constraints: {u_min: -3}"),
       "job.yaml:11: axes[0].constraints.u_min: value -3 is outside the safety clamp u_max 1 "
       "(|u| <= 1)"},
      {"ConstraintChangeAboveTheClamp", "init",
       job_with("    r_n: 5.0e-5",
                "    r_n: 5.0e-5\n    du_max: 0.1\n    constraints: {du_max: 0.5}"),
       "job.yaml:11: axes[0].constraints.du_max: value 0.5 is outside the safety clamp du_max 0.1"},
      {"ConstraintChangeZero", "init",
       job_with("    r_n: 5.0e-5", "    r_n: 5.0e-5\n    constraints: {du_max: 0}"),
       "job.yaml:10: axes[0].constraints.du_max: value 0 is out of range (du_max 0 must be a "
       "finite number > 0)"},
      {"ConstraintBoundsCrossed", "init",
       job_with("    r_n: 5.0e-5", "    r_n: 5.0e-5\n    constraints: {u_min: 1, u_max: 0.5}"),
       "job.yaml:10: axes[0].constraints.u_max: value 0.5 is not above u_min 1, expected u_min < "
       "u_max"},
      {"ConstraintsEmpty", "init",
       job_with("    r_n: 5.0e-5", "    r_n: 5.0e-5\n    constraints: {}"),
       "job.yaml:10: axes[0].constraints: no bound given, expected at least one of u_min, u_max, "
       "du_max"},
      {"ConstraintMaxIterationsZero", "init",
       job_with("    r_n: 5.0e-5",
                "    r_n: 5.0e-5\n    constraints: {u_max: 1, max_iterations: 0}"),
       "job.yaml:10: axes[0].constraints.max_iterations: value 0 is out of range, expected an "
       "integer from 1 to 100000000 (products with Q^-1)"},
      {"ConstraintMaxIterationsNotAnInteger", "init",
       job_with("    r_n: 5.0e-5",
                "    r_n: 5.0e-5\n    constraints: {u_max: 1, max_iterations: 2.5}"),
       "job.yaml:10: axes[0].constraints.max_iterations: '2.5' is not an integer, expected an "
       "integer"},
      {"ConstraintsOnlyABudget", "init",
       job_with("    r_n: 5.0e-5", "    r_n: 5.0e-5\n    constraints: {max_iterations: 10}"),
       "job.yaml:10: axes[0].constraints: no bound given, expected at least one of u_min, u_max, "
       "du_max"},
      {"ConstraintUnknownKey", "init",
       job_with("    r_n: 5.0e-5", "    r_n: 5.0e-5\n    constraints: {umax: 1}"),
       "job.yaml:10: axes[0].constraints.umax: unknown key 'umax' (did you mean 'u_max'?)"},
      {"ConstraintsNotAMapping", "init",
       job_with("    r_n: 5.0e-5", "    r_n: 5.0e-5\n    constraints: 1"),
       "job.yaml:10: axes[0].constraints: got '1', expected a mapping like {u_min: -1, u_max: 1, "
       "du_max: 0.2}"},
      {"ConstraintNotANumber", "init",
       job_with("    r_n: 5.0e-5", "    r_n: 5.0e-5\n    constraints: {u_max: big}"),
       "job.yaml:10: axes[0].constraints.u_max: 'big' is not a number, expected a number"},
      // model_free: alpha, step > 0; every axis model_free when one is.
      {"ModelFreeAlphaZero", "init",
       "samples: 5\naxes:\n  - name: joint1\n    algorithm: model_free\n    alpha: 0\n"
       "  - name: joint2\n    algorithm: model_free\n",
       "job.yaml:5: axes[0].alpha: value 0 is out of range (alpha 0 must be a finite number > 0)"},
      {"ModelFreeStepSteepest", "init",
       "samples: 5\naxes:\n  - name: joint1\n    algorithm: model_free\n"
       "  - name: joint2\n    algorithm: model_free\n    step: steepest\n",
       "job.yaml:7: axes[1].step: 'steepest' is not a number, expected step > 0 (model_free has "
       "no steepest rule)"},
      {"ModelFreeStepNegative", "init",
       "samples: 5\naxes:\n  - name: joint1\n    algorithm: model_free\n    step: -1\n"
       "  - name: joint2\n    algorithm: model_free\n",
       "job.yaml:5: axes[0].step: value -1 is out of range (step -1 must be a finite number > 0)"},
      {"ModelFreeBesideAnotherAlgorithm", "init",
       "samples: 5\naxes:\n  - name: joint1\n    algorithm: model_free\n"
       "  - name: joint2\n    algorithm: traditional\n    l_filter: {gain: 0.9, shift: 1}\n",
       "job.yaml:6: axes[1].algorithm: traditional beside the model_free axis joint1, expected "
       "every axis model_free when one is"},
      {"ModelFreeUnstableModel", "init",
       "samples: 5\naxes:\n  - name: joint1\n    algorithm: model_free\n"
       "    model: {num: [0, 1], den: [1, -1.5]}\n  - name: joint2\n    algorithm: model_free\n",
       "job.yaml:5: axes[0].model.den: pole 1.5 (|pole| 1.5) is on or outside the unit circle"},
      {"NotAStore", "store", "this is not a database, just text\n", "s.db: not an ilc store"},
      {"OtherSqlite", "store_other", "",
       "s.db: not an ilc store (an SQLite file without the ilc application id)"},
      {"NewerSchema", "store_newer", "",
       "s.db: store schema version 99 was written by a newer ilc, expected version 4 or older"},
      {"MissingStore", "store_missing", "", "missing.db: no such store"},
      {"MissingOption", "cli_missing_option", "", "--measured is required"},
      {"BadOptionValue", "cli_bad_value", "", "--iteration"},
      {"OutputDirectoryMissing", "update_outdir", "",
       "--out nodir/u2.csv: directory nodir does not exist"},
  };
  return c;
}

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class BadInput : public ::testing::TestWithParam<Case> {};

TEST_P(BadInput, ExitsWithStatus2OneLineAndLeavesTheStoreUnchanged) {
  const Case& c = GetParam();
  ScratchDir dir;
  write_text(dir / "job.yaml", good_job);
  auto r = run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;
  write_text(dir / "y.csv", good_y);
  r = run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u1.csv"}, dir.path());
  ASSERT_EQ(r.status, 0) << r.err;

  std::vector<std::string> args;
  fs::path store = dir / "s.db";
  if (c.command == "update") {
    write_text(dir / "y.csv", c.file);
    args = {"update", "--store", "s.db", "--measured", "y.csv", "--out", "u2.csv"};
  } else if (c.command == "update_applied") {
    write_text(dir / "y2.csv", "joint1,joint2\n1,2\n1,2\n1,2\n1,2\n1,2\n");
    write_text(dir / "a.csv", c.file);
    args = {"update",    "--store", "s.db",  "--measured", "y2.csv",
            "--applied", "a.csv",   "--out", "u2.csv"};
  } else if (c.command == "update_missing") {
    args = {"update", "--store", "s.db", "--measured", "nope.csv", "--out", "u2.csv"};
  } else if (c.command == "cli_missing_option") {
    args = {"update", "--store", "s.db", "--out", "u2.csv"};
  } else if (c.command == "cli_bad_value") {
    args = {"export", "--store", "s.db", "--iteration", "one", "--out", "u2.csv"};
  } else if (c.command == "update_outdir") {
    write_text(dir / "y.csv", "joint1,joint2\n1,2\n1,2\n1,2\n1,2\n1,2\n");
    args = {"update", "--store", "s.db", "--measured", "y.csv", "--out", "nodir/u2.csv"};
  } else if (c.command == "init") {
    write_text(dir / "job.yaml", c.file);
    store = dir / "new.db";
    args = {"init", "job.yaml", "--store", "new.db", "--out", "u0new.csv"};
  } else if (c.command == "store") {
    write_text(dir / "s.db", c.file);
    args = {"history", "--store", "s.db"};
  } else if (c.command == "store_other") {
    fs::remove(dir / "s.db");
    sql(dir / "s.db", "CREATE TABLE t(x); INSERT INTO t VALUES (1);");
    args = {"update", "--store", "s.db", "--measured", "y.csv", "--out", "u2.csv"};
  } else if (c.command == "store_newer") {
    // A newer ilc writes its version into the header and the meta table alike (one of them
    // alone is damage, tested in test_store.cpp).
    sql(dir / "s.db",
        "PRAGMA user_version=99; UPDATE meta SET value = '99' WHERE key = 'schema_version'");
    args = {"update", "--store", "s.db", "--measured", "y.csv", "--out", "u2.csv"};
  } else if (c.command == "store_missing") {
    store = dir / "missing.db";
    args = {"history", "--store", "missing.db"};
  }
  const bool existed = fs::exists(store);
  const std::string before = read_text(store);

  r = run_ilc(args, dir.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find(c.expect), std::string::npos)
      << "stderr: " << r.err << "expected: " << c.expect;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.rfind("ilc: error: ", 0), 0u) << r.err;
  EXPECT_EQ(fs::exists(store), existed) << "the store must not be created or removed";
  EXPECT_EQ(read_text(store), before) << "the store must be unchanged";
  EXPECT_FALSE(fs::exists(dir / "u2.csv")) << "no output on bad input";
  EXPECT_FALSE(fs::exists(dir / "u0new.csv")) << "no output on bad input";
}

INSTANTIATE_TEST_SUITE_P(Table, BadInput, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return info.param.name;
                         });

TEST(BadInputStore, BadInputAfterATrialLeavesTheStoreBytesAndTheNextUpdateRecordsTrial1) {
  // After one recorded trial, a bad --measured file changes no byte of the store, and the next
  // good update records trial 1 (the bad submission took no trial number).
  ScratchDir dir;
  write_text(dir / "job.yaml", good_job);
  ASSERT_EQ(run_ilc({"init", "job.yaml", "--store", "s.db", "--out", "u0.csv"}, dir.path()).status,
            0);
  write_text(dir / "y.csv", good_y);
  ASSERT_EQ(
      run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv"}, dir.path())
          .status,
      0);
  write_text(dir / "bad.csv", "joint1,joint2\n1,2\n");
  const std::string before = read_text(dir / "s.db");
  EXPECT_EQ(
      run_ilc({"update", "--store", "s.db", "--measured", "bad.csv", "--out", "u.csv"}, dir.path())
          .status,
      2);
  EXPECT_EQ(read_text(dir / "s.db"), before) << "bad input must not change a byte of the store";
  write_text(dir / "y.csv", "joint1,joint2\n1,2\n1,2\n1,2\n1,2\n1,2\n");
  auto r =
      run_ilc({"update", "--store", "s.db", "--measured", "y.csv", "--out", "u.csv"}, dir.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("recorded trial 1"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace ilc::test
