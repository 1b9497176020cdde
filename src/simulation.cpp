#include "ilc/simulation.hpp"

#include <random>

namespace ilc {

std::vector<TrialRecord> simulate(const LearningAlgorithm& algorithm, const TransferFunction& G0,
                                  const SimulationOptions& o) {
  const Eigen::Index n = algorithm.samples();
  require(o.trials >= 0, "trials", o.trials, ">= 0");
  require_non_negative(o.r_n, "true r_n", "variance");
  require_non_negative(o.r_delta_d, "true r_delta_d", "variance");
  Vector d = o.disturbance.size() ? o.disturbance : Vector::Zero(n);
  require_signal(d, n, "disturbance");
  const bool tracking = o.reference.size() != 0;
  if (tracking) require_signal(o.reference, n, "reference");

  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double sn = std::sqrt(o.r_n), sd = std::sqrt(o.r_delta_d);

  LearningState state = algorithm.initial_state();
  StepWorkspace workspace;
  std::vector<TrialRecord> records;
  records.reserve(static_cast<std::size_t>(o.trials));
  Vector y(n);
  for (int k = 0; k < o.trials; ++k) {
    // Fig. 3: u is added to the reference of the closed loop G0; z = y - r.
    const Vector z = tracking ? Vector(G0.filter(state.u + o.reference) - o.reference + d)
                              : Vector(G0.filter(state.u) + d);
    for (Eigen::Index t = 0; t < n; ++t) y[t] = z[t] + sn * gauss(rng);
    TrialRecord rec;
    rec.true_norm_inf = z.lpNorm<Eigen::Infinity>();
    rec.true_norm_2 = z.norm();
    rec.report = algorithm.step(state, y, nullptr, workspace);
    records.push_back(rec);
    for (Eigen::Index t = 0; t < n; ++t) d[t] += sd * gauss(rng);  // (2)
  }
  return records;
}

}  // namespace ilc
