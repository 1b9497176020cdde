// Example 4: the ILC families side by side (issue 11) on the paper's plant.
//
// The setting of example 1: the model is (19), G = 0.1 q^-1 / (1 - 0.9 q^-1); the true closed
// loop G0 adds an unmodelled, lightly damped resonance at 0.3 of Nyquist (model error); the
// measurement noise has the paper's variance r_n = 5e-5; the reference is a smooth move and
// back. Each family learns from the same noisy data, with the same Q / weight filter where it
// takes one (the paper's 2nd-order Butterworth at 0.2, zero phase):
//   adaptive      Algorithm 1 with the paper's design (Section V-C)
//   traditional   (14), Q = H H^T, L = 0.9 q^4
//   norm_optimal  W = 1, rho = 0, lambda = 0.01, weight_filter H
//   gradient      fixed step beta = 1 / |G|^2 (from the model), Q = H H^T
//   steepest      Owens' steepest descent, Q = H H^T
//   inverse       gamma = 0.5, stable inverse of the model, Q = H H^T
//   pd            kp = 0.9, kd = 0.3, shift 1, Q = H H^T
//   model_free    beta = 1 / |G|^2 as gradient, alpha = 1: G^T e_k measured by an adjoint
//                 trial (two trials per k, both noisy; no model, no Q)
//   norm_opt_box  norm_optimal's weights without the filter (W = 1, lambda = 0.1), with
//                 |u| <= 0.3 and |u_{k+1} - u_k| <= 0.1 (constraints, the QP solved to 1e-9)
//   adaptive_box  Algorithm 1 with u_{k+1} the constrained optimum of the LQ criterion (12),
//                 the same bounds
// It prints |z_k|_2 (true error, no noise) at k = 1, 5, 10, 20, one row per family, and with
// --csv FILE every |z_k|_2 (columns k, then one per family) for a plot.
// Checks itself (exit 1 otherwise): every family must end below its first trial's error or
// within 1.2 times the noise level |n|_2 (several start near it at n = 500), and each QP must
// reach the KKT residual 1e-9.
//
// Run: example_04_families [--quick] [--csv FILE]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "example_plant.hpp"

using namespace ilc;

using example::reference;
using example::true_plant;

int main(int argc, char** argv) {
  Eigen::Index n = 500;
  std::string csv;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) {
      n = 200;
    } else if (std::strcmp(argv[i], "--csv") == 0 && i + 1 < argc) {
      csv = argv[++i];
    } else {
      std::fprintf(stderr, "usage: %s [--quick] [--csv FILE]\n", argv[0]);
      return 2;
    }
  }
  constexpr int trials = 21;  // k = 0 .. 20
  const TransferFunction G = paper::motor_model(1);
  const TransferFunction H = paper::weight_filter();
  const SignalOperatorPtr Q = zero_phase_filter(H, n);
  // |G|_2^2 of the lifted model by power iteration on G^T G (the gradient's step bound).
  Vector x = Vector::Ones(n);
  double g2 = 0.0;
  for (int it = 0; it < 500; ++it) {
    const Vector y = G.filter_adjoint(G.filter(x));
    g2 = y.norm() / x.norm();
    x = y / y.norm();
  }

  const InputConstraints box{.u_min = -0.3, .u_max = 0.3, .du_max = 0.1};
  std::vector<std::pair<std::string, std::shared_ptr<LearningAlgorithm>>> families = {
      {"adaptive", std::make_shared<KalmanIlc>(make_lq(G, paper::lq_weights(), n),
                                               paper::kalman_options(GainRule::adaptive))},
      {"traditional", std::make_shared<TraditionalIlc>(paper::traditional_ilc(n))},
      {"norm_optimal",
       std::make_shared<NormOptimalIlc>(G, NormOptimalOptions{1.0, 0.0, 0.01, H}, n)},
      {"gradient", std::make_shared<GradientIlc>(make_model_operator(G, n),
                                                 GradientOptions{StepRule::fixed, 1.0 / g2}, Q)},
      {"steepest", std::make_shared<GradientIlc>(make_model_operator(G, n),
                                                 GradientOptions{StepRule::steepest, 1.0}, Q)},
      {"inverse", std::make_shared<InverseIlc>(make_stable_inverse(G, n), 0.5, Q)},
      {"pd", std::make_shared<PdIlc>(PdOptions{0.9, 0.3, 1}, n, Backend::automatic, Q)},
      {"model_free", std::make_shared<ModelFreeIlc>(n, ModelFreeOptions{1.0, 1.0 / g2})},
      {"norm_opt_box",
       std::make_shared<ConstrainedNormOptimalIlc>(
           G, n, NormOptimalWeights{.error_weight = 1.0, .input_weight = 0.0, .change_weight = 0.1},
           box)},
      {"adaptive_box",
       std::make_shared<ConstrainedKalmanIlc>(G, paper::lq_weights(), n,
                                              paper::kalman_options(GainRule::adaptive), box)},
  };

  SimulationOptions o;
  o.trials = trials;
  o.reference = reference(n);
  o.r_n = paper::r_n;
  o.seed = 2002;
  std::printf(
      "The families against the paper's plant with an unmodelled resonance, n = %ld, noise\n"
      "variance r_n = 5e-5 (|n|_2 ~ %.3f). |z_k|_2 of the true error z = y - r; trial 1 is the\n"
      "first with a learned input (k = 0 has u = 0).\n\n",
      static_cast<long>(n), std::sqrt(paper::r_n * static_cast<double>(n)));
  std::printf("%-13s %10s %10s %10s %10s\n", "family", "k = 1", "k = 5", "k = 10", "k = 20");
  std::vector<std::vector<double>> curves;
  bool ok = true;
  for (const auto& [name, alg] : families) {
    // model_free: every k is a nominal and an adjoint trial; the table shows the nominal ones.
    const bool pairs = name == "model_free";
    SimulationOptions run = o;
    run.trials = pairs ? 2 * trials : trials;
    const auto rec = simulate(*alg, true_plant(), run);
    std::vector<double> c;
    long solver = 0;
    double residual = 0.0;
    for (const auto& r : rec) {
      if (!r.report.adjoint_trial) c.push_back(r.true_norm_2);
      solver = std::max(solver, r.report.solver_iterations.value_or(0));
      residual = std::max(residual, r.report.solver_residual.value_or(0.0));
    }
    std::printf("%-13s %10.4f %10.4f %10.4f %10.4f", name.c_str(), c[1], c[5], c[10], c[20]);
    if (alg->name() != name && (name == "norm_opt_box" || name == "adaptive_box")) {
      std::printf("   QP: at most %ld products, KKT residual <= %.1e", solver, residual);
      if (!(residual <= 1e-9)) {
        std::fprintf(stderr, "%s: the QP stopped at the KKT residual %.3g\n", name.c_str(),
                     residual);
        ok = false;
      }
    }
    std::printf("\n");
    const double noise = std::sqrt(paper::r_n * static_cast<double>(n));
    if (!(c[20] < std::max(c[1], 1.2 * noise))) {
      std::fprintf(stderr, "%s: |z_20|_2 %.4g is not below |z_1|_2 %.4g or 1.2 |n|_2 %.4g\n",
                   name.c_str(), c[20], c[1], 1.2 * noise);
      ok = false;
    }
    curves.push_back(std::move(c));
  }
  if (!csv.empty()) {
    std::ofstream out(csv);
    out << "k";
    for (const auto& f : families) out << "," << f.first;
    out << "\n";
    out.precision(17);
    for (int k = 0; k < trials; ++k) {
      out << k;
      for (const auto& c : curves) out << "," << c[static_cast<std::size_t>(k)];
      out << "\n";
    }
  }
  return ok ? 0 : 1;
}
