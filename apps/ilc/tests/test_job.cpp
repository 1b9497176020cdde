// Unit tests of the job parser: defaults equal the library's, every documented key is read.
#include <gtest/gtest.h>

#include <cmath>

#include "errors.hpp"
#include "job.hpp"
#include "numbers.hpp"

namespace ilc::app {
namespace {

TEST(Job, DefaultsAreTheLibrarys) {
  const Job job = parse_job("samples: 10\naxes:\n  - name: a\n    model: {num: [0.1]}\n", "j.yaml");
  ASSERT_EQ(job.axes.size(), 1u);
  const AxisSpec& a = job.axes[0];
  const ilc::KalmanOptions o;
  const ilc::LqWeights w;
  EXPECT_EQ(a.algorithm, AlgorithmKind::adaptive);
  EXPECT_EQ(a.p0, o.p0);
  EXPECT_EQ(a.r_n, o.r_n);
  EXPECT_EQ(a.r_delta_d, o.r_delta_d);
  EXPECT_EQ(a.kappa, o.kappa);
  EXPECT_EQ(a.zeta, w.zeta);
  EXPECT_EQ(a.delta_g, w.delta_g);
  EXPECT_EQ(a.den, std::vector<double>{1.0});
  EXPECT_EQ(a.backend, ilc::Backend::automatic);
  EXPECT_EQ(a.diverge_after, 3);
  EXPECT_FALSE(a.weight_filter);
  EXPECT_FALSE(a.u_max);
  EXPECT_FALSE(job.sample_time);
  EXPECT_FALSE(job.time_column);
}

TEST(Job, EveryKeyIsRead) {
  const Job job = parse_job(R"(samples: 500
sample_time: 0.004
diverge_after: 5
axes:
  - name: joint1
    reference: ref.csv
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: fixed_gain
    zeta: 1000
    weight_filter: {order: 3, cutoff: 0.25}
    p0: 2.0e4
    r_n: 6.0e-5
    r_delta_d: 2.0e-6
    delta_g: 0.5
    kappa: 0.7
    backend: dense
    u_max: 3
    du_max: 0.5
  - name: joint2
    algorithm: traditional
    q_filter: {order: 2, cutoff: 0.2}
    l_filter: {gain: 0.9, shift: -4}
    diverge_after: 2
)", "j.yaml");
  ASSERT_EQ(job.axes.size(), 2u);
  const AxisSpec& a = job.axes[0];
  EXPECT_EQ(job.samples, 500);
  EXPECT_EQ(job.sample_time, 0.004);
  EXPECT_EQ(a.reference, "ref.csv");
  EXPECT_EQ(a.num, (std::vector<double>{0.0, 0.1}));
  EXPECT_EQ(a.den, (std::vector<double>{1.0, -0.9}));
  EXPECT_EQ(a.algorithm, AlgorithmKind::fixed_gain);
  EXPECT_EQ(a.zeta, 1000);
  ASSERT_TRUE(a.weight_filter);
  EXPECT_EQ(a.weight_filter->order, 3);
  EXPECT_EQ(a.weight_filter->cutoff, 0.25);
  EXPECT_EQ(a.p0, 2e4);
  EXPECT_EQ(a.r_n, 6e-5);
  EXPECT_EQ(a.r_delta_d, 2e-6);
  EXPECT_EQ(a.delta_g, 0.5);
  EXPECT_EQ(a.kappa, 0.7);
  EXPECT_EQ(a.backend, ilc::Backend::dense);
  EXPECT_EQ(a.u_max, 3.0);
  EXPECT_EQ(a.du_max, 0.5);
  EXPECT_EQ(a.diverge_after, 5);
  EXPECT_EQ(a.key_lines.at("kappa"), 15);
  const AxisSpec& b = job.axes[1];
  EXPECT_EQ(b.algorithm, AlgorithmKind::traditional);
  ASSERT_TRUE(b.q_filter);
  EXPECT_EQ(b.q_filter->order, 2);
  EXPECT_EQ(b.l_gain, 0.9);
  EXPECT_EQ(b.l_shift, -4);
  EXPECT_EQ(b.diverge_after, 2);
  // Both designs build through the library.
  EXPECT_NO_THROW(make_algorithm(job, a));
  EXPECT_NO_THROW(make_algorithm(job, b));
}

TEST(Job, LibraryErrorsArePrefixedWithFileLineAndAxis) {
  // Whatever the library rejects comes back as an input error naming the job file, the line
  // of the axis and the axis (here a value the parser would have caught, set behind its back).
  Job job = parse_job("samples: 4\naxes:\n  - name: a\n    model: {num: [0.1]}\n", "j.yaml");
  job.axes[0].r_n = -1.0;
  try {
    make_algorithm(job, job.axes[0]);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("j.yaml:3: axes[0] (a): r_n -1", 0), 0u) << e.what();
  }
}

TEST(Job, DesignRangesAreTheLibrarysWithTheKeyPathPrefixed) {
  // One source of truth: each message carries the library's own check, behind file:line: key.
  struct Case {
    std::string key_line, expect;
  };
  const std::string head = "samples: 4\naxes:\n  - name: a\n    model: {num: [0.1]}\n";
  for (const Case& c : std::vector<Case>{
           {"    p0: 0\n", "j.yaml:5: axes[0].p0: value 0 is out of range (p0 0 must be a finite number > 0)"},
           {"    r_delta_d: -1\n",
            "j.yaml:5: axes[0].r_delta_d: value -1 is out of range (r_delta_d -1 must be a finite variance >= 0)"},
           {"    zeta: -2\n", "j.yaml:5: axes[0].zeta: value -2 is out of range (zeta -2 must be a finite number > 0)"},
           {"    delta_g: -0.5\n",
            "j.yaml:5: axes[0].delta_g: value -0.5 is out of range (delta_g -0.5 must be a finite number >= 0)"},
           {"    algorithm: fixed_gain\n    kappa: 1.5\n",
            "j.yaml:6: axes[0].kappa: value 1.5 is out of range (kappa 1.5 must be in (0, 1])"},
           {"    weight_filter: {order: 9, cutoff: 0.2}\n",
            "j.yaml:5: axes[0].weight_filter.order: value 9 is out of range (Butterworth order 9 must be an "
            "integer in 1..8)"},
       }) {
    try {
      parse_job(head + c.key_line, "j.yaml");
      ADD_FAILURE() << "no error for " << c.key_line;
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), c.expect);
    }
  }
}

TEST(Job, PolesAreTheRootsOfTheDenominator) {
  // Manufactured: den = (1 - 0.3 q^-1)(1 + 1.02 q^-1)(1 - 2 rho cos(w) q^-1 + rho^2 q^-2), one
  // pole outside the unit circle (-1.02), the others inside.
  const double rho = 0.8, w = 2.0;
  const double c1 = -2.0 * rho * std::cos(w), c2 = rho * rho;
  // (1 - 0.3x)(1 + 1.02x) = 1 + 0.72x - 0.306x^2
  const std::vector<double> a = {1.0, 0.72, -0.306};
  std::vector<double> den(5, 0.0);
  for (int i = 0; i < 3; ++i) {
    den[i] += a[i];
    den[i + 1] += a[i] * c1;
    den[i + 2] += a[i] * c2;
  }
  std::string list;
  for (double d : den) list += (list.empty() ? "" : ", ") + format_number(d);
  const std::string job = "samples: 4\naxes:\n  - name: a\n    model: {num: [0.1], den: [" + list + "]}\n";
  try {
    parse_job(job, "j.yaml");
    FAIL() << "an unstable model was accepted";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("j.yaml:4: axes[0].model.den: pole -1.0", 0), 0u) << msg;
    const double pole = std::stod(msg.substr(msg.find("pole ") + 5));
    EXPECT_NEAR(pole, -1.02, 1e-12) << msg;
  }
  // Scaled by a0 = 2, and with the unstable factor replaced by (1 + 0.98 q^-1): accepted.
  const std::string stable = "samples: 4\naxes:\n  - name: a\n    model: {num: [0.1], den: [2, " +
                             format_number(2 * (0.68 + c1)) + ", " +
                             format_number(2 * (-0.294 + 0.68 * c1 + c2)) + ", " +
                             format_number(2 * (-0.294 * c1 + 0.68 * c2)) + ", " +
                             format_number(2 * (-0.294 * c2)) + "]}\n";
  EXPECT_NO_THROW(parse_job(stable, "j.yaml"));
}

}  // namespace
}  // namespace ilc::app
