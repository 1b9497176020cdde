// GroupLearner (group.hpp) against AxisLearner: a decoupled group with the per-output gain is,
// axis by axis, the SISO AxisLearner with its reference, limits and watchdog; the per-axis view
// (split / join) round-trips exactly; a refused or failed update leaves the state unchanged.
#include <random>

#include "ilc/group.hpp"
#include "ilc/mimo_algorithms.hpp"
#include "mimo_testing.hpp"

namespace ilc {
namespace {

using testing::error_message;
using testing::random_coupled;
using testing::random_stable;
using testing::random_vector;

struct DecoupledCase {
  int m = 3;
  Eigen::Index n = 40;
  std::vector<TransferFunction> diagonal;
  std::shared_ptr<const MimoKalmanIlc> group;
  std::vector<std::shared_ptr<const KalmanIlc>> siso;
};

DecoupledCase decoupled_case(std::mt19937_64& rng, GainRule rule) {
  DecoupledCase c;
  for (int i = 0; i < c.m; ++i) c.diagonal.push_back(random_stable(rng, 1 + i, true, 0.9));
  MimoLqWeights w;
  w.zeta = 30.0;
  w.delta_g = 0.4;
  MimoKalmanOptions o;
  o.rule = rule;
  o.r_n = {5e-5, 3e-4, 1e-3};
  o.kappa = 0.7;
  c.group = std::make_shared<MimoKalmanIlc>(
      make_dense_mimo_lq(TransferMatrix::diagonal(c.diagonal), w, c.n), o);
  for (int i = 0; i < c.m; ++i) {
    LqWeights sw;
    sw.zeta = w.zeta;
    sw.delta_g = w.delta_g;
    KalmanOptions so;
    so.rule = rule;
    so.r_n = o.r_n[static_cast<std::size_t>(i)];
    so.kappa = o.kappa;
    c.siso.push_back(std::make_shared<KalmanIlc>(
        make_dense_lq(c.diagonal[static_cast<std::size_t>(i)], sw, c.n), so));
  }
  return c;
}

Vector seg(const Vector& v, int j, Eigen::Index n) { return v.segment(j * n, n); }

// A decoupled group is AxisLearner on every axis: the reference, each axis's own limits (one
// clips, one does not, one has none), each axis's watchdog, and the applied input that differs
// from the computed one on the clipped axis.
TEST(GroupLearner, DecoupledGroupEqualsAxisLearnerOnEveryAxis) {
  std::mt19937_64 rng(2024);
  for (GainRule rule : {GainRule::adaptive, GainRule::fixed, GainRule::kalman}) {
    const DecoupledCase c = decoupled_case(rng, rule);
    const Eigen::Index n = c.n;
    const Vector r = random_vector(rng, c.m * n);
    std::vector<InputLimits> limits(3);
    limits[0].du_max = 0.05;  // clips: the applied input then differs from u_k
    limits[1].u_max = 1e6;    // never clips
    std::vector<WatchdogOptions> watch(3);
    watch[2].after = 2;
    GroupLearner::Options go;
    go.reference = r;
    go.limits = limits;
    go.watchdog = watch;
    const GroupLearner group(c.group, c.m, go);
    std::vector<AxisLearner> axes;
    for (int j = 0; j < c.m; ++j) {
      AxisLearner::Options ao;
      ao.reference = seg(r, j, n);
      ao.limits = limits[static_cast<std::size_t>(j)];
      ao.watchdog = watch[static_cast<std::size_t>(j)];
      axes.emplace_back(c.siso[static_cast<std::size_t>(j)], ao);
    }
    GroupState gs = group.initial_state();
    std::vector<AxisState> as;
    for (const auto& a : axes) as.push_back(a.initial_state());
    GroupWorkspace ws;
    int clipped = 0;
    for (int k = 0; k < 8; ++k) {
      // The plant: each axis's model times 1.2, plus the repeating r and noise.
      Vector y(c.m * n);
      for (int j = 0; j < c.m; ++j)
        y.segment(j * n, n) =
            1.2 * c.diagonal[static_cast<std::size_t>(j)].filter(seg(gs.output, j, n)) +
            0.5 * seg(r, j, n);
      y += random_vector(rng, c.m * n, 0.01);
      const GroupUpdate gu = group.update(gs, y, nullptr, ws);
      ASSERT_TRUE(gu.committed);
      ASSERT_EQ(gu.axes.size(), 3u);
      for (int j = 0; j < c.m; ++j) {
        const auto J = static_cast<std::size_t>(j);
        const AxisUpdate au = axes[J].update(as[J], seg(y, j, n));
        ASSERT_TRUE(au.committed);
        ILC_EXPECT_NEAR_REL(seg(gs.learning.u, j, n), as[J].learning.u, 1e-12);
        ILC_EXPECT_NEAR_REL(seg(gs.learning.z_hat, j, n), as[J].learning.z_hat, 1e-12);
        ILC_EXPECT_NEAR_REL(seg(gs.output, j, n), as[J].output, 1e-12);
        EXPECT_NEAR(*gu.axes[J].kappa, *au.report.kappa, 1e-12);
        // p and r_delta are reported by the adaptive and kalman rules only (none: fixed).
        ASSERT_EQ(gu.axes[J].p.has_value(), au.report.p.has_value());
        ASSERT_EQ(au.report.p.has_value(), rule != GainRule::fixed);
        if (au.report.p) {
          EXPECT_NEAR(*gu.axes[J].p, *au.report.p, 1e-12 * *au.report.p);
        }
        EXPECT_NEAR(gu.axes[J].norm_2, au.report.norm_2, 1e-12 * au.report.norm_2);
        EXPECT_NEAR(gu.axes[J].norm_inf, au.report.norm_inf, 1e-12 * au.report.norm_inf);
        EXPECT_EQ(gu.clip[J].du_clipped, au.clip.du_clipped);
        EXPECT_EQ(gu.clip[J].u_clipped, au.clip.u_clipped);
        EXPECT_EQ(gu.watchdog[J].growth_count, au.watchdog.growth_count);
        EXPECT_EQ(gs.watchdog[J], as[J].watchdog);
        clipped += gu.clip[J].clipped();
      }
      EXPECT_TRUE(gu.report.kappa_outputs.size() == 3);
      EXPECT_EQ(gs.learning.iteration, k + 1);
    }
    EXPECT_GT(clipped, 0) << "the du_max of axis 0 never clipped: the applied path is untested";
  }
}

// A group of one axis is AxisLearner exactly (bit for bit), with the SISO algorithm itself.
TEST(GroupLearner, OneAxisGroupIsAxisLearnerBitForBit) {
  std::mt19937_64 rng(7);
  const DecoupledCase c = decoupled_case(rng, GainRule::adaptive);
  AxisLearner::Options ao;
  ao.reference = random_vector(rng, c.n);
  ao.limits.u_max = 0.3;
  GroupLearner::Options go;
  go.reference = ao.reference;
  go.limits = {ao.limits};
  const AxisLearner axis(c.siso[0], ao);
  const GroupLearner group(c.siso[0], 1, go);
  AxisState as = axis.initial_state();
  GroupState gs = group.initial_state();
  for (int k = 0; k < 5; ++k) {
    const Vector y = c.diagonal[0].filter(as.output) + random_vector(rng, c.n, 0.2);
    axis.update(as, y);
    group.update(gs, y);
    EXPECT_EQ(gs.learning, as.learning);
    EXPECT_TRUE(bitwise_equal(gs.output, as.output));
    EXPECT_EQ(gs.watchdog.front(), as.watchdog);
  }
}

// One diverging axis under `refuse` refuses the whole group, and nothing changes.
TEST(GroupLearner, ARefusingAxisRefusesTheGroupAndLeavesTheStateUnchanged) {
  std::mt19937_64 rng(99);
  const DecoupledCase c = decoupled_case(rng, GainRule::adaptive);
  std::vector<WatchdogOptions> watch(3);
  watch[1].after = 1;
  watch[1].policy = WatchdogPolicy::refuse;
  GroupLearner::Options go;
  go.watchdog = watch;
  const GroupLearner group(c.group, c.m, go);
  GroupState gs = group.initial_state();
  Vector y = random_vector(rng, c.m * c.n);
  ASSERT_TRUE(group.update(gs, y).committed);
  y.segment(c.n, c.n) *= 10.0;  // axis 1 grows
  const GroupState before = gs;
  const GroupUpdate refused = group.update(gs, y);
  EXPECT_FALSE(refused.committed);
  EXPECT_TRUE(refused.watchdog[1].refuse);
  EXPECT_FALSE(refused.watchdog[0].refuse);
  EXPECT_EQ(gs, before);
  // Bad input: an exception, and the state is unchanged too.
  Vector bad = y;
  bad[2 * c.n + 3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(error_message([&] { group.update(gs, bad); }).find("measured signal sample"),
            std::string::npos);
  EXPECT_EQ(gs, before);
  EXPECT_NE(error_message([&] { group.update(gs, Vector::Zero(c.n)); }).find("measured signal"),
            std::string::npos);
  EXPECT_EQ(gs, before);
}

// split and join: the per-axis view of a coupled group's state round-trips exactly, for both
// gain structures and a state waiting for nothing; join refuses what no group state gives.
TEST(GroupLearner, SplitAndJoinRoundTripAndRefuseMismatches) {
  std::mt19937_64 rng(4242);
  const Eigen::Index n = 30;
  const TransferMatrix G = random_coupled(rng, 2, 2);
  MimoLqWeights w;
  w.zeta = 10.0;
  w.delta_g = 0.5;
  for (GainStructure gain : {GainStructure::per_output, GainStructure::scalar}) {
    MimoKalmanOptions o;
    o.gain = gain;
    const auto alg = std::make_shared<MimoKalmanIlc>(make_dense_mimo_lq(G, w, n), o);
    const GroupLearner group(alg, 2);
    GroupState s = group.initial_state();
    for (int k = 0; k < 3; ++k) group.update(s, G.filter(s.output, n) + random_vector(rng, 2 * n));
    const std::vector<AxisState> axes = group.split(s);
    ASSERT_EQ(axes.size(), 2u);
    for (int j = 0; j < 2; ++j) {
      const auto J = static_cast<std::size_t>(j);
      EXPECT_TRUE(bitwise_equal(axes[J].learning.u, seg(s.learning.u, j, n)));
      EXPECT_TRUE(bitwise_equal(axes[J].output, seg(s.output, j, n)));
      EXPECT_EQ(axes[J].learning.p,
                gain == GainStructure::per_output ? s.learning.p_outputs[j] : s.learning.p);
      EXPECT_EQ(axes[J].learning.p_outputs.size(), 0);
      EXPECT_EQ(axes[J].learning.iteration, 3);
    }
    EXPECT_EQ(group.join(axes), s);
    std::vector<AxisState> bad = axes;
    bad[1].learning.iteration = 2;
    EXPECT_NE(error_message([&] { group.join(bad); }).find("axis 1 is at trial 2, expected 3"),
              std::string::npos);
    bad = axes;
    bad[0].learning.u.resize(n - 1);
    EXPECT_NE(error_message([&] { group.join(bad); }).find("samples"), std::string::npos);
    if (gain == GainStructure::scalar) {
      bad = axes;
      bad[1].learning.p *= 2.0;
      EXPECT_NE(error_message([&] { group.join(bad); }).find("expected one p for the group"),
                std::string::npos);
    }
    EXPECT_NE(error_message([&] { group.join({axes[0]}); }).find("expected 2"), std::string::npos);
  }
}

// AxisLearner on a group algorithm carries p_outputs to the next trial (it once kept p_0).
TEST(GroupLearner, AxisLearnerOnAGroupAlgorithmCarriesThePerOutputP) {
  std::mt19937_64 rng(12);
  const DecoupledCase c = decoupled_case(rng, GainRule::adaptive);
  const AxisLearner axis(c.group);
  const GroupLearner group(c.group, c.m);
  AxisState as = axis.initial_state();
  GroupState gs = group.initial_state();
  for (int k = 0; k < 3; ++k) {
    const Vector y = random_vector(rng, c.m * c.n);
    axis.update(as, y);
    group.update(gs, y);
    EXPECT_EQ(as.learning, gs.learning);
  }
  EXPECT_LT(as.learning.p_outputs.maxCoeff(), 1e3);  // p_0 = 1e4 moved on
}

TEST(GroupLearner, RefusesBadOptions) {
  std::mt19937_64 rng(5);
  const DecoupledCase c = decoupled_case(rng, GainRule::adaptive);
  EXPECT_EQ(error_message([&] { GroupLearner(nullptr, 2); }),
            "GroupLearner needs a learning algorithm, got none");
  EXPECT_NE(error_message([&] { GroupLearner(c.group, 7); }).find("multiple of the 7 axes"),
            std::string::npos);
  GroupLearner::Options o;
  o.limits.resize(2);
  EXPECT_EQ(error_message([&] { GroupLearner(c.group, 3, o); }),
            "limits has 2 entries, expected 0 or 3 (one per axis)");
  o.limits.assign(3, InputLimits{});
  o.limits[2].u_max = -1.0;
  EXPECT_NE(error_message([&] { GroupLearner(c.group, 3, o); }).find("u_max"), std::string::npos);
  GroupLearner::Options r;
  r.reference = Vector::Zero(c.n);
  EXPECT_NE(error_message([&] { GroupLearner(c.group, 3, r); }).find("reference"),
            std::string::npos);
}

}  // namespace
}  // namespace ilc
