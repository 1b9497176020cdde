// Example 1: the paper's design (Section V-C) in simulation.
//
// The model is (19), G = 0.1 q^-1 / (1 - 0.9 q^-1). The true closed loop G0 adds an
// unmodelled, lightly damped resonance near the learning bandwidth (a substantial model
// error). The reference is a smooth move and back; the measurement noise has the variance
// r_n of the design. Three algorithms learn on the same data, as in the paper's comparison:
// adaptive (Algorithm 1), the same with kappa fixed at 0.99, and the traditional ILC (14)
// with Q = 2nd-order Butterworth at 0.2 (zero phase) and L = 0.9 q^4.
//
// Run: example_01_paper_simulation [--quick] [--trials K]
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <string>

#include "example_plant.hpp"

using namespace ilc;

using example::reference;
using example::true_plant;

int main(int argc, char** argv) {
  int trials = 30;
  Eigen::Index n = 500;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) {
      trials = 8;
      n = 200;
    } else if (std::strcmp(argv[i], "--trials") == 0 && i + 1 < argc) {
      trials = std::stoi(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: %s [--quick] [--trials K]\n", argv[0]);
      return 2;
    }
  }
  // The design of Section V-C (ilc/paper.hpp): model (19) of motor 1, zeta = 1e3, H a
  // 2nd-order Butterworth at 0.2, Delta_G = 0.5 I; p0 = 1e4, r_n = 5e-5, r_delta_d = 1e-6.
  const LqOperatorPtr lq = make_lq(paper::motor_model(1), paper::lq_weights(), n);
  const KalmanIlc a(lq, paper::kalman_options(GainRule::adaptive)),
      f(lq, paper::kalman_options(GainRule::fixed));
  const TraditionalIlc t = paper::traditional_ilc(n);

  SimulationOptions o;
  o.trials = trials;
  o.reference = reference(n);
  o.r_n = paper::r_n;
  o.seed = 2002;
  const auto ra = simulate(a, true_plant(), o), rf = simulate(f, true_plant(), o),
             rt = simulate(t, true_plant(), o);

  std::printf(
      "Paper design (Section V-C) against a plant with an unmodelled resonance, n = %ld,\n"
      "noise variance r_n = 5e-5 (|n|_2 ~ %.3f). Norms of the true error z = y - r.\n\n",
      static_cast<long>(n), std::sqrt(paper::r_n * static_cast<double>(n)));
  std::printf(
      "   k | adaptive: |z|inf    |z|2   kappa | fixed 0.99: |z|inf    |z|2 | traditional: |z|inf  "
      "  |z|2\n");
  for (int k = 0; k < trials; ++k) {
    std::printf("%4d | %15.5f %7.4f %7.4f | %17.5f %7.4f | %18.5f %7.4f\n", k, ra[k].true_norm_inf,
                ra[k].true_norm_2, *ra[k].report.kappa, rf[k].true_norm_inf, rf[k].true_norm_2,
                rt[k].true_norm_inf, rt[k].true_norm_2);
  }
  std::printf(
      "\np_inf = %.4g, kappa_inf = %.4f (the paper prints 5.5e-6 and 0.10 from a misprinted "
      "(17))\n",
      p_infinity(paper::r_n, paper::r_delta_d), kappa_infinity(paper::r_n, paper::r_delta_d));
  return 0;
}
