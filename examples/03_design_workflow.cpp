// Example 3: from a new machine to a checked design, with the numbers of docs/tuning.md.
//
// The machine: two lightly damped closed loops (8 Hz and 12 Hz, damping 0.1) in series, a
// 3-sample delay, sampled at 1 kHz, trials of n = 2000 samples, white measurement noise. The
// user's model has both resonances 6 % too low and the gain 8 % too high (a model "6-10 % off").
// The program
//   1. runs the design the user first wrote (adaptive, r_delta_d from kappa_inf = 0.2,
//      delta_g 0.5, weight filter cutoff 0.2) for 10 trials against the machine, and the same
//      with delta_g 3 and 0;
//   2. identifies the machine from a PRBS trial (ARX 4,1 with delay 3), estimates the model error
//      and r_n from two repeated trials;
//   3. checks the first design and the revised one (cutoff below the resonances) on the user's
//      model, the identified model and the machine itself;
//   4. runs the revised design.
// Run: example_03_design_workflow [--quick]   (--quick: n = 500 samples for the lifted check)
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>

#include "ilc/ilc.hpp"

using namespace ilc;

namespace {

constexpr double kSampleTime = 0.001;
constexpr Eigen::Index kSamples = 2000;
constexpr double kDamping = 0.03;
constexpr double kNoiseVariance = 1e-10;  // (10 um)^2 in metres^2

/// A unit-gain resonance at f Hz with damping ratio d, discretised by its poles.
TransferFunction resonance(double f, double d) {
  const double wn = 2 * std::numbers::pi * f * kSampleTime;
  const double r = std::exp(-d * wn), th = wn * std::sqrt(1 - d * d);
  const double a1 = -2 * r * std::cos(th), a2 = r * r;
  return TransferFunction({1 + a1 + a2}, {1, a1, a2});
}

TransferFunction loop(double f1, double f2, double gain) {
  return TransferFunction({0, 0, 0, gain}, {1})
      .series(resonance(f1, kDamping))
      .series(resonance(f2, kDamping));
}

std::string coefficients(const std::vector<double>& c) {
  std::string s;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (i) s += ',';
    s += format_value(c[i]);
  }
  return s;
}

Vector noise(std::mt19937_64& rng, Eigen::Index n, double variance) {
  std::normal_distribution<double> N(0.0, std::sqrt(variance));
  Vector v(n);
  for (auto& x : v) x = N(rng);
  return v;
}

/// The repeating error without learning: a smooth move of 10 mm through the closed loop.
Vector disturbance(const TransferFunction& G0) {
  Vector r(kSamples);
  for (Eigen::Index t = 0; t < kSamples; ++t) {
    const double s = std::min(1.0, 1.25 * t / double(kSamples - 1));
    r[t] = 0.005 * (1 - std::cos(2 * std::numbers::pi * s));
  }
  return G0.filter(r) - r;
}

struct Design {
  GainRule rule;
  double delta_g, cutoff;
  double zeta = 1e3;
  int order = 2;  ///< of the Butterworth weight filter
};

KalmanIlc make(const TransferFunction& G, const Design& d, double r_delta_d) {
  LqWeights w;
  w.zeta = d.zeta;
  w.H = butterworth(d.order, d.cutoff);
  w.delta_g = d.delta_g;
  KalmanOptions o;
  o.rule = d.rule;
  o.p0 = 1e4;
  o.r_n = kNoiseVariance;
  o.r_delta_d = r_delta_d;
  return KalmanIlc(make_lq(G, w, kSamples), o);
}

void run(const char* what, const KalmanIlc& ilc, const TransferFunction& G0, const Vector& d) {
  SimulationOptions s;
  s.trials = 10;
  s.disturbance = d;
  s.r_n = kNoiseVariance;
  s.seed = 7;
  const auto records = simulate(ilc, G0, s);
  std::printf("%s\n  k   |z|_2      kappa_k\n", what);
  for (const auto& r : records)
    std::printf("  %-3ld %-10.4g %.4g\n", r.report.iteration, r.report.norm_2,
                r.report.kappa.value_or(NAN));
}

void check(const char* what, const TransferFunction& G, const Design& d, double kappa_min,
           const std::vector<std::pair<const char*, TransferFunction>>& plants,
           Eigen::Index n_lifted) {
  const KalmanMap map{G, d.zeta, butterworth(d.order, d.cutoff), kappa_min, 1.0};
  std::printf("check %s (zeta %g, weight filter order %d cutoff %g, kappa in [%.3g, %.3g])\n", what,
              d.zeta, d.order, d.cutoff, map.kappa_min, map.kappa_max);
  for (const auto& [name, P] : plants) {
    const MapReport f = analyse_frequency(map, P);
    const MapReport l = analyse_lifted(map, P, n_lifted);
    std::printf(
        "  %-16s frequency: norm %.4g (w/pi %.4f, kappa %.3g)   lifted n=%ld: rho %.4g norm %.4g "
        "-> %s, %s\n",
        name, f.norm, f.omega_norm / std::numbers::pi, f.kappa_norm, static_cast<long>(n_lifted),
        l.rho, l.norm, l.converges() ? "converges" : "DOES NOT CONVERGE",
        l.monotonic() ? "monotonic" : "not monotonic");
  }
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::string(argv[1]) == "--quick";
  const Eigen::Index n_lifted = quick ? 300 : 1000;
  const TransferFunction G0 = loop(8.0, 12.0, 1.0);         // the machine
  const TransferFunction G_user = loop(7.52, 11.28, 1.08);  // 6 % low, 8 % high gain
  const Vector d = disturbance(G0);
  std::printf("machine: num [%s] den [%s]\n", coefficients(G0.num()).c_str(),
              coefficients(G0.den()).c_str());
  std::printf("user's model: num [%s] den [%s]\n\n", coefficients(G_user.num()).c_str(),
              coefficients(G_user.den()).c_str());

  // 1. The design the user wrote, and the two delta_g variations.
  const double r_dd = r_delta_d_for_kappa(kNoiseVariance, 0.2);
  const double kinf = kappa_infinity(kNoiseVariance, r_dd);
  std::printf("r_n %g, r_delta_d %g (kappa_inf %.3g), noise floor sqrt(n r_n) = %.4g\n\n",
              kNoiseVariance, r_dd, kinf, std::sqrt(kSamples * kNoiseVariance));
  const Design first{GainRule::adaptive, 0.5, 0.2};
  run("1a. adaptive, delta_g 0.5, zeta 1000, cutoff 0.2 (the user's first design)",
      make(G_user, first, r_dd), G0, d);
  run("1b. adaptive, delta_g 3", make(G_user, {GainRule::adaptive, 3.0, 0.2}, r_dd), G0, d);
  run("1c. adaptive, delta_g 0 (= kalman)", make(G_user, {GainRule::adaptive, 0.0, 0.2}, r_dd), G0,
      d);

  // 2. Identify the machine: a PRBS within +-1 mm, two repeated trials for the noise.
  std::mt19937_64 rng(11);
  const Vector u = excitation({kSamples, 0.05, ExcitationKind::prbs, 0.02, 3});
  const Vector y1 = G0.filter(u) + noise(rng, kSamples, kNoiseVariance);
  const Vector y2 = G0.filter(u) + noise(rng, kSamples, kNoiseVariance);
  const ArxResult id = identify_arx(u, y1, {4, 2, 3});
  const NoiseEstimate rn = estimate_noise_variance({y1, y2});
  const ModelErrorModel err = model_error_model(id.model, u, y1, {60, 2.0});
  const ModelErrorBound bound = relative_error_bound(err, id.model);
  std::printf(
      "\n2. identify (PRBS +-50 mm, band 0.02; ARX 4,2, delay 3): num [%s] den [%s]\n   fit %.2f "
      "%%, residual variance %.3g; "
      "noise: r_n %.3g (+-%.2g %%)\n   model error: max in band 0.02 %.3g, in band 0.01 %.3g\n",
      coefficients(id.model.num()).c_str(), coefficients(id.model.den()).c_str(), id.fit_percent,
      id.residual_variance, rn.r_n, 100 * rn.relative_std, max_in_band(bound, 0.02),
      max_in_band(bound, 0.01));
  auto relative_error = [](const TransferFunction& P, const TransferFunction& G, double band) {
    double m = 0;
    for (int i = 0; i <= 2000; ++i) {
      const double w = std::numbers::pi * band * i / 2000;
      m = std::max(m, std::abs(frequency_response(P, w) - frequency_response(G, w)) /
                          std::abs(frequency_response(G, w)));
    }
    return m;
  };
  std::printf(
      "   the user's model against the machine: max |G0 - G|/|G| %.3g below 0.01, %.3g below 0.02, "
      "%.3g "
      "below 0.2 of Nyquist\n",
      relative_error(G0, G_user, 0.01), relative_error(G0, G_user, 0.02),
      relative_error(G0, G_user, 0.2));

  // 3. Check the first design and the revised one.
  const std::vector<std::pair<const char*, TransferFunction>> plants = {
      {"model", G_user}, {"identified", id.model}, {"machine", G0}};
  std::printf("\n3.\n");
  check("first design", G_user, first, kinf, plants, n_lifted);
  // Learn only below the resonances, where the model is within 20 %: order 4 at 2.5 Hz, and a
  // smaller zeta so that little is learned where the relative error exceeds 1.
  const Design revised{GainRule::adaptive, 0.0, 0.005, 10.0, 4};
  check("revised design", G_user, revised, kinf, plants, n_lifted);

  // 4. Run the revised design.
  std::printf("\n");
  run("4. revised: adaptive, delta_g 0, zeta 10, weight filter order 4 at 0.005 (2.5 Hz)",
      make(G_user, revised, r_dd), G0, d);
  return 0;
}
