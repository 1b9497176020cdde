// Unit tests of the job parser: defaults equal the library's, every documented key is read.
#include <gtest/gtest.h>

#include "errors.hpp"
#include "job.hpp"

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

}  // namespace
}  // namespace ilc::app
