// AxisLearner: z = y - r, the applied-input decision, limits and watchdog, each checked against
// the same steps done by hand on the bare algorithm.
#include <cmath>

#include "testing.hpp"

namespace ilc {
namespace {

using ilc::testing::error_message;
using ilc::testing::random_vector;

std::shared_ptr<const LearningAlgorithm> paper_kalman(Eigen::Index n) {
  return std::make_shared<KalmanIlc>(
      make_lq(paper::motor_model(1), paper::lq_weights(), n, Backend::dense),
      paper::kalman_options());
}

TEST(AxisLearner, WithoutLimitsIsTheAlgorithmOnYMinusR) {
  const Eigen::Index n = 30;
  std::mt19937_64 rng(3);
  const auto alg = paper_kalman(n);
  const Vector r = random_vector(rng, n);
  const AxisLearner axis(alg, {r, {}, {}});
  AxisState s = axis.initial_state();
  LearningState by_hand = alg->initial_state();
  EXPECT_EQ(s.learning, by_hand);
  EXPECT_TRUE(same_values(s.output, by_hand.u));
  AxisWorkspace ws;
  for (int k = 0; k < 4; ++k) {
    const Vector y = random_vector(rng, n);
    const AxisUpdate up = axis.update(s, y, nullptr, ws);
    const Vector z = y - r;
    const TrialReport rep = alg->step(by_hand, z);
    EXPECT_TRUE(up.committed);
    EXPECT_FALSE(up.applied_differs);
    EXPECT_FALSE(up.clip.clipped());
    EXPECT_EQ(up.report.norm_2, z.norm());
    EXPECT_EQ(up.report.kappa, rep.kappa);
    EXPECT_EQ(s.learning, by_hand) << k;
    EXPECT_TRUE(bitwise_equal(up.output, by_hand.u));
    EXPECT_TRUE(bitwise_equal(s.output, by_hand.u));
  }
}

TEST(AxisLearner, NoReferenceMeansZIsY) {
  const Eigen::Index n = 12;
  const auto alg = paper_kalman(n);
  const AxisLearner axis(alg);
  AxisState s = axis.initial_state();
  LearningState by_hand = alg->initial_state();
  const Vector y = Vector::LinSpaced(n, -1.0, 2.0);
  axis.update(s, y);
  alg->step(by_hand, y);
  EXPECT_EQ(s.learning, by_hand);
}

TEST(AxisLearner, ClippedOutputIsTheNextAppliedInput) {
  const Eigen::Index n = 40;
  std::mt19937_64 rng(5);
  const auto alg = paper_kalman(n);
  const InputLimits limits{0.05, 0.02};
  const AxisLearner axis(alg, {std::nullopt, limits, {}});
  AxisState s = axis.initial_state();
  LearningState by_hand = alg->initial_state();
  Vector sent = by_hand.u;  // u_0 = 0 within the bounds
  bool any_differs = false;
  for (int k = 0; k < 6; ++k) {
    const Vector y = random_vector(rng, n, 0.3);
    const AxisUpdate up = axis.update(s, y);
    // By hand: the algorithm sees the input sent only when it differs from its own u_k.
    const bool differs = !bitwise_equal(sent, by_hand.u);
    EXPECT_EQ(up.applied_differs, differs);
    any_differs = any_differs || differs;
    alg->step(by_hand, y, differs ? &sent : nullptr);
    Vector next = by_hand.u;
    const ClipReport clip = limits.apply(sent, next);
    EXPECT_EQ(up.clip.du_clipped, clip.du_clipped);
    EXPECT_EQ(up.clip.u_clipped, clip.u_clipped);
    for (Eigen::Index t = 0; t < n; ++t) {
      EXPECT_LE(std::abs(up.output[t] - sent[t]), 0.02);
      EXPECT_LE(std::abs(up.output[t]), 0.05);
    }
    sent = next;
    EXPECT_EQ(s.learning, by_hand);
    EXPECT_TRUE(bitwise_equal(s.output, sent));
    EXPECT_TRUE(bitwise_equal(up.output, sent));
  }
  EXPECT_TRUE(any_differs);  // the case exercised what it names
}

TEST(AxisLearner, ExplicitAppliedInputIsUsed) {
  const Eigen::Index n = 20;
  std::mt19937_64 rng(6);
  const auto alg = paper_kalman(n);
  const AxisLearner axis(alg);
  AxisState s = axis.initial_state();
  LearningState by_hand = alg->initial_state();
  const Vector y = random_vector(rng, n), applied = random_vector(rng, n, 0.01);
  const AxisUpdate up = axis.update(s, y, &applied);
  EXPECT_TRUE(up.applied_differs);
  alg->step(by_hand, y, &applied);
  EXPECT_EQ(s.learning, by_hand);
  // The computed input passed explicitly is the same as none.
  AxisState a = s, b = s;
  const Vector y2 = random_vector(rng, n), u = s.learning.u;
  EXPECT_FALSE(axis.update(a, y2, &u).applied_differs);
  axis.update(b, y2);
  EXPECT_EQ(a, b);
}

TEST(AxisLearner, RefusedTrialLeavesTheStateUnchanged) {
  const Eigen::Index n = 10;
  const auto alg = paper_kalman(n);
  const AxisLearner axis(alg, {std::nullopt, {}, WatchdogOptions{2, 0.01, WatchdogPolicy::refuse}});
  AxisState s = axis.initial_state();
  const Vector y = Vector::Ones(n);
  EXPECT_TRUE(axis.update(s, y).committed);
  EXPECT_TRUE(axis.update(s, 2.0 * y).watchdog.growth);
  const AxisState before = s;
  const AxisUpdate up = axis.update(s, 4.0 * y);
  EXPECT_TRUE(up.watchdog.diverging);
  EXPECT_TRUE(up.watchdog.refuse);
  EXPECT_FALSE(up.committed);
  EXPECT_EQ(s, before);
  EXPECT_EQ(up.output.size(), n);  // what would have been sent, for the message
  // Under warn the same trial is learned and flagged.
  const AxisLearner warn(alg, {std::nullopt, {}, WatchdogOptions{2, 0.01, WatchdogPolicy::warn}});
  const AxisUpdate w = warn.update(s, 4.0 * y);
  EXPECT_TRUE(w.watchdog.diverging);
  EXPECT_FALSE(w.watchdog.refuse);
  EXPECT_TRUE(w.committed);
  EXPECT_EQ(s.learning.iteration, 3);
  EXPECT_EQ(s.watchdog.growth, 2);
}

TEST(AxisLearner, BadInputThrowsAndLeavesTheStateUnchanged) {
  const Eigen::Index n = 8;
  const auto alg = paper_kalman(n);
  const AxisLearner axis(alg, {Vector::Zero(n), InputLimits{1.0, 0.5}, {}});
  AxisState s = axis.initial_state();
  axis.update(s, Vector::Ones(n));
  const AxisState before = s;
  AxisWorkspace ws;
  Vector y = Vector::Ones(n);
  y[3] = NAN;
  EXPECT_EQ(error_message([&] { axis.update(s, y, nullptr, ws); }),
            "measured signal sample 3 is nan, expected a finite number");
  EXPECT_EQ(error_message([&] { axis.update(s, Vector::Ones(n + 1), nullptr, ws); }),
            "measured signal has 9 samples, expected 8");
  const Vector short_applied = Vector::Zero(2);
  EXPECT_EQ(error_message([&] { axis.update(s, Vector::Ones(n), &short_applied, ws); }),
            "applied input has 2 samples, expected 8");
  AxisState broken = s;
  broken.output.resize(3);
  EXPECT_EQ(error_message([&] { axis.update(broken, Vector::Ones(n)); }),
            "axis state output has 3 samples, expected 8");
  EXPECT_EQ(s, before);
}

TEST(AxisLearner, BadConstructionIsRejected) {
  const auto alg = paper_kalman(8);
  EXPECT_EQ(error_message([&] { AxisLearner(nullptr); }),
            "AxisLearner needs a learning algorithm, got none");
  EXPECT_EQ(error_message([&] {
              AxisLearner(alg, {Vector::Zero(7), {}, {}});
            }),
            "reference has 7 samples, expected 8");
  EXPECT_EQ(error_message([&] {
              AxisLearner(alg, {std::nullopt, InputLimits{0.0, {}}, {}});
            }),
            "u_max 0 must be a finite number > 0");
}

TEST(AxisLearner, WorkspaceReuseIsBitIdentical) {
  const Eigen::Index n = 25;
  std::mt19937_64 rng(9);
  const auto alg = paper_kalman(n);
  const AxisLearner axis(alg, {random_vector(rng, n), InputLimits{0.1, 0.03}, {}});
  AxisState a = axis.initial_state(), b = a;
  AxisWorkspace ws;
  for (int k = 0; k < 5; ++k) {
    const Vector y = random_vector(rng, n);
    axis.update(a, y, nullptr, ws);
    axis.update(b, y);  // fresh workspace each time
    ASSERT_EQ(a, b) << k;
  }
}

}  // namespace
}  // namespace ilc
