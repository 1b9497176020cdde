// The README's library snippet, run for a few trials against a first-order plant: built only
// from the installed headers and library. Exits 0 when the error shrank as Algorithm 1 says it
// must on an exact model (||z_k||_2 falls from trial 0 to the last).
#include <cstdio>
#include <ilc/ilc.hpp>

int main() {
  const Eigen::Index n = 200;
  ilc::TransferFunction G({0.0, 0.1}, {1.0, -0.9});  // model (19), powers of q^-1
  ilc::LqWeights w;
  w.zeta = 1e3;                    // W_z = zeta I
  w.H = ilc::butterworth(2, 0.2);  // W_u^-1 = H H^T
  w.delta_g = 0.5;                 // Delta_G = 0.5 I
  ilc::KalmanIlc learner(ilc::make_lq(G, w, n), ilc::KalmanOptions{});
  ilc::LearningState s = learner.initial_state();
  ilc::Vector r(n);
  for (Eigen::Index t = 0; t < n; ++t) r[t] = t < n / 2 ? 1.0 : 0.0;
  double first = 0.0, last = 0.0;
  for (int k = 0; k < 5; ++k) {
    const ilc::Vector y = G.filter(s.u);  // the machine
    const ilc::Vector z = y - r;          // the library takes z_k = y_k - r
    const ilc::TrialReport report = learner.step(s, z);
    if (k == 0) first = report.norm_2;
    last = report.norm_2;
    std::printf("trial %d: |z|_2 %.6g\n", k, report.norm_2);
  }
  if (!(last < 0.5 * first)) {
    std::printf("expected |z|_2 to fall below half of trial 0's (%.6g), got %.6g\n", first, last);
    return 1;
  }
  return 0;
}
