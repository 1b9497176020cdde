// Example 5: three coupled axes learned one by one and as a group (issue 15).
//
// The plant couples neighbouring axes: y_i = g (u_i + a (u_{i-1} + u_{i+1})), a = 0.6,
//   G = C g,  C = [[1, a, 0], [a, 1, a], [0, a, 1]],  g = 0.5 q^-1 / (1 - 0.6 q^-1),
// so that C's eigenvalues are 1 and 1 +- a sqrt(2) = 1.85, 0.15: one direction of the inputs
// (u_0 - sqrt(2) u_1 + u_2) moves the outputs almost seven times less than each axis's model g
// says. Each axis follows its own smooth move r_i = c_i (1 - cos(2 pi t / n)) / 2 (c = 1, -0.5,
// 0.8) with measurement noise of variance 5e-5, and |u_i| <= 4.5 on every axis: at the peak of
// the move the exact input G^-1 r needs about (C^-1 c)_1 / g(1) = -4.51 on axis 1 (the static
// value; the move is slow), and learning from noisy trials asks for a little more, so the
// limits act on a few samples there.
//   decentralised  one KalmanIlc per axis on its own model g (AxisLearner with u_max)
//   group          MimoKalmanIlc on the 3 x 3 model, per-output gain (GroupLearner with the
//                  same u_max per axis)
// Both use Algorithm 1's adaptive rule with zeta = 1e5, delta_g = 0.1, p0 = 1e4, r_n = 5e-5.
// It prints |e_k|_2 (the true error, without noise) per trial and axis, the samples the limits
// clipped, and the largest |u_{k+1}| each asked for before the limits.
// Checks itself (exit 1 otherwise): the group ends with every axis below 5 % of its first
// error, and the decentralised axes end at least 5 times above the group's on some axis.
//
// Run: example_05_coupled_axes [--quick]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include "ilc/ilc.hpp"

using namespace ilc;

int main(int argc, char** argv) {
  Eigen::Index n = 400;
  int trials = 31;  // k = 0 .. 30
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) {
      n = 200;
      trials = 21;
    } else {
      std::fprintf(stderr, "usage: %s [--quick]\n", argv[0]);
      return 2;
    }
  }
  constexpr int m = 3;
  constexpr double a = 0.6;
  constexpr double u_max = 4.5;
  constexpr double r_n = 5e-5;
  const TransferFunction g({0.0, 0.5}, {1.0, -0.6});
  const TransferFunction ga({0.0, 0.5 * a}, {1.0, -0.6});
  const TransferFunction zero = TransferFunction::gain(0.0);
  const TransferMatrix plant({{g, ga, zero}, {ga, g, ga}, {zero, ga, g}});

  // References r_i, stacked.
  const double amplitude[m] = {1.0, -0.5, 0.8};
  Vector r(m * n);
  for (int i = 0; i < m; ++i)
    for (Eigen::Index t = 0; t < n; ++t)
      r[i * n + t] = 0.5 * amplitude[i] *
                     (1.0 - std::cos(2.0 * std::numbers::pi * static_cast<double>(t) /
                                     static_cast<double>(n)));

  // Decentralised: one AxisLearner per axis on the SISO model g.
  LqWeights sw;
  sw.zeta = 1e5;
  sw.delta_g = 0.1;
  KalmanOptions so;
  so.r_n = r_n;
  const auto axis_algorithm = std::make_shared<KalmanIlc>(make_lq(g, sw, n), so);
  std::vector<AxisLearner> axes;
  std::vector<AxisState> axis_states;
  for (int i = 0; i < m; ++i) {
    AxisLearner::Options o;
    o.reference = Vector(r.segment(i * n, n));
    o.limits.u_max = u_max;
    axes.emplace_back(axis_algorithm, o);
    axis_states.push_back(axes.back().initial_state());
  }

  // The group: MimoKalmanIlc on the 3 x 3 model through one GroupLearner.
  MimoLqWeights w;
  w.zeta = sw.zeta;
  w.delta_g = sw.delta_g;
  MimoKalmanOptions go;
  go.r_n = {r_n};
  GroupLearner::Options gopt;
  gopt.reference = r;
  gopt.limits.assign(m, InputLimits{u_max, std::nullopt});
  const GroupLearner group(std::make_shared<MimoKalmanIlc>(make_mimo_lq(plant, w, n), go), m, gopt);
  GroupState group_state = group.initial_state();

  std::mt19937_64 rng(2026);
  std::normal_distribution<double> noise(0.0, std::sqrt(r_n));
  auto noisy = [&](Vector y) {
    for (double& v : y) v += noise(rng);
    return y;
  };

  std::printf(
      "|e_k|_2 per axis (true error, no noise); clipped = samples the u_max limits moved\n");
  std::printf("%3s  %-32s %7s  %-32s %7s\n", "k", "decentralised  axis 0  1  2", "clipped",
              "group  axis 0  1  2", "clipped");
  std::vector<std::vector<double>> dec(trials), grp(trials);
  double dec_largest = 0.0, grp_largest = 0.0;  // max |u_{k+1}| before the limits
  for (int k = 0; k < trials; ++k) {
    // Decentralised: every axis sends its u_k, the coupled plant answers all of them.
    Vector u(m * n);
    for (int i = 0; i < m; ++i) u.segment(i * n, n) = axis_states[i].output;
    const Vector y = plant.filter(u, n);
    const Vector y_noisy = noisy(y);
    Eigen::Index dec_clipped = 0;
    for (int i = 0; i < m; ++i) {
      dec[k].push_back((y.segment(i * n, n) - r.segment(i * n, n)).norm());
      const AxisUpdate up = axes[i].update(axis_states[i], Vector(y_noisy.segment(i * n, n)));
      dec_clipped += up.clip.u_clipped;
      dec_largest = std::max(dec_largest, up.clip.largest_u);
    }
    // The group.
    const Vector yg = plant.filter(group_state.output, n);
    for (int i = 0; i < m; ++i)
      grp[k].push_back((yg.segment(i * n, n) - r.segment(i * n, n)).norm());
    const GroupUpdate gu = group.update(group_state, noisy(yg));
    Eigen::Index grp_clipped = 0;
    for (const ClipReport& c : gu.clip) {
      grp_clipped += c.u_clipped;
      grp_largest = std::max(grp_largest, c.largest_u);
    }
    std::printf("%3d  %9.3e %9.3e %9.3e   %7ld  %9.3e %9.3e %9.3e   %7ld\n", k, dec[k][0],
                dec[k][1], dec[k][2], static_cast<long>(dec_clipped), grp[k][0], grp[k][1],
                grp[k][2], static_cast<long>(grp_clipped));
  }

  std::printf("largest |u_{k+1}| before the limits: decentralised %.3f, group %.3f (u_max %.1f)\n",
              dec_largest, grp_largest, u_max);

  // Self-check.
  constexpr double kGroupEnds = 0.05;     // group's last |e|_2 below this fraction of its first
  constexpr double kDecentralised = 5.0;  // decentralised last above this times the group's
  bool ok = true, stalls = false;
  for (int i = 0; i < m; ++i) {
    if (!(grp.back()[i] < kGroupEnds * grp.front()[i])) {
      std::printf("FAIL: group axis %d ends at %.3e, not below %.0f %% of %.3e\n", i, grp.back()[i],
                  100.0 * kGroupEnds, grp.front()[i]);
      ok = false;
    }
    stalls = stalls || dec.back()[i] > kDecentralised * grp.back()[i];
  }
  if (!stalls) {
    std::printf("FAIL: decentralised learning is within %.0f times the group's on every axis\n",
                kDecentralised);
    ok = false;
  }
  return ok ? 0 : 1;
}
