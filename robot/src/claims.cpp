#include "ilc/robot/claims.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <ilc/design.hpp>
#include <ilc/paper.hpp>
#include <ilc/types.hpp>
#include <iomanip>
#include <limits>
#include <sstream>

#include "text.hpp"

namespace ilc::robot {

using namespace claim_thresholds;

namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
const std::array<std::string, 3> kMain = {"adaptive", "fixed_gain", "traditional"};

using text::fixed;

std::string num(double v, int digits = 3) { return text::significant(v, digits); }

double mean_tail(const std::vector<double>& v, std::size_t from) {
  double s = 0.0;
  std::size_t n = 0;
  for (std::size_t i = from; i < v.size(); ++i, ++n) s += v[i];
  return n ? s / static_cast<double>(n) : kNan;
}

// Transient score: mean over k >= 1 of |y_k|_2 / |y_0|_2 (lower is better).
double transient(const std::vector<double>& y2) {
  if (y2.size() < 2 || y2[0] <= 0.0) return kNan;
  return mean_tail(y2, 1) / y2[0];
}

std::string verdict_of(int hits, int total) {
  if (total == 0) return "not run";
  if (hits == total) return "agrees";
  if (hits == 0) return "does not agree";
  return "partly";
}

// The claim's verdict when an algorithm it needs was not run.
bool missing(const DesignView& v, std::initializer_list<const char*> algorithms, Claim& c) {
  for (const char* a : algorithms) {
    if (!v.has(a)) {
      c.observed = std::string("not evaluated: the run did not include the ") + a + " algorithm.";
      c.verdict = "not run";
      return true;
    }
  }
  return false;
}

// The data-free Kalman kappa sequence of one motor's design.
std::vector<double> free_kappa(const DesignView& v, const std::string& e, int m,
                               double r_delta_d_factor = 1.0) {
  const AxisDesign& a = v.design().axis(e, m);
  return data_free_kappa(v.iterations(), v.design().p0, a.r_n, r_delta_d_factor * a.r_delta_d);
}

}  // namespace

DesignView::DesignView(const ComparisonResult& result, const std::string& design)
    : result_(&result) {
  const auto it = std::find_if(result.designs.begin(), result.designs.end(),
                               [&](const DesignValues& d) { return d.name == design; });
  if (it == result.designs.end())
    throw InvalidArgument("design '" + design + "' is not in the result");
  design_ = &*it;
  for (const CaseInfo& c : result.cases) experiments_.push_back(c.name);
}

bool DesignView::has(const std::string& algorithm) const {
  return std::any_of(result_->iterations.begin(), result_->iterations.end(),
                     [&](const IterationRecord& x) {
                       return x.design == design_->name && x.algorithm == algorithm;
                     });
}

std::vector<double> DesignView::series(const std::string& experiment, const std::string& algorithm,
                                       int motor, double IterationRecord::*field) const {
  std::vector<const IterationRecord*> sel;
  for (const IterationRecord& x : result_->iterations) {
    if (x.design == design_->name && x.experiment == experiment && x.algorithm == algorithm &&
        x.motor == motor) {
      sel.push_back(&x);
    }
  }
  std::sort(sel.begin(), sel.end(), [](auto* a, auto* b) { return a->iteration < b->iteration; });
  std::vector<double> out;
  for (const IterationRecord* x : sel) out.push_back(x->*field);
  return out;
}

std::vector<const PathRecord*> DesignView::paths(const std::string& experiment,
                                                 const std::string& algorithm) const {
  std::vector<const PathRecord*> sel;
  for (const PathRecord& p : result_->paths) {
    if (p.design == design_->name && p.experiment == experiment && p.algorithm == algorithm)
      sel.push_back(&p);
  }
  std::sort(sel.begin(), sel.end(), [](auto* a, auto* b) { return a->iteration < b->iteration; });
  return sel;
}

Growth growth_of(const std::vector<double>& y) {
  Growth g;
  if (y.empty()) return g;
  const auto it = std::min_element(y.begin(), y.end());
  g.kmin = static_cast<int>(it - y.begin());
  g.min = *it;
  g.growth = y.back() / *it;
  g.grows = g.growth > kGrowthFactor && g.kmin < static_cast<int>(y.size()) - 1;
  return g;
}

std::vector<double> data_free_kappa(int K, double p0, double r_n, double r_delta_d) {
  std::vector<double> k;
  double p = p0;
  for (int i = 0; i < K; ++i) {
    k.push_back(kappa_of(p, r_n));
    p = p_next(p, r_n, r_delta_d);
  }
  return k;
}

Claim claim_adaptive_transient(const DesignView& v) {
  Claim c{"V-D", "The transient of the learning is best with the adaptive ILC.", "", ""};
  if (missing(v, {"adaptive", "fixed_gain", "traditional"}, c)) return c;
  int wins = 0, total = 0;
  std::ostringstream obs;
  obs << "Transient score = mean over k >= 1 of |y_k|_2 / |y_0|_2 (adaptive / fixed / "
         "traditional): ";
  for (const auto& e : v.experiments()) {
    for (int m = 1; m <= 3; ++m) {
      std::array<double, 3> s{};
      for (std::size_t a = 0; a < kMain.size(); ++a)
        s[a] = transient(v.series(e, kMain[a], m, &IterationRecord::motor_2));
      const bool win = s[0] <= s[1] && s[0] <= s[2];
      wins += win;
      ++total;
      obs << e << " m" << m << " " << fixed(s[0], 3) << "/" << fixed(s[1], 3) << "/"
          << fixed(s[2], 3) << (win ? "" : " (not best)") << "; ";
    }
  }
  obs << "adaptive best in " << wins << " of " << total << ".";
  c.observed = obs.str();
  c.verdict = verdict_of(wins, total);
  return c;
}

Claim claim_fixed_gain_not_robust(const DesignView& v) {
  Claim c{"V-D", "", "", ""};
  c.claim =
      "The fixed-gain design (kappa = " + num(v.design().kappa) +
      ") is not as robust: |y_k| of motor 1 in experiment 1 starts growing after 6-7 iterations.";
  if (missing(v, {"fixed_gain"}, c)) return c;
  std::ostringstream obs;
  int grows = 0, total = 0;
  bool m1e1 = false;
  int m1e1_k = -1;
  for (const auto& e : v.experiments()) {
    for (int m = 1; m <= 3; ++m) {
      const auto y = v.series(e, "fixed_gain", m, &IterationRecord::motor_2);
      if (y.empty()) continue;
      const Growth g = growth_of(y);
      grows += g.grows;
      ++total;
      if (e == v.experiments().front() && m == 1) {
        m1e1 = g.grows;
        m1e1_k = g.kmin;
      }
      obs << e << " m" << m << ": min at k=" << g.kmin << ", last/min " << fixed(g.growth, 2)
          << "; ";
    }
  }
  obs << "grows (last/min > " << kGrowthFactor << ") in " << grows << " of " << total
      << " (paper: only motor 1 of exp 1).";
  c.observed = obs.str();
  const bool like_paper = grows == 1 && m1e1_k >= kPaperGrowthFirst && m1e1_k <= kPaperGrowthLast;
  c.verdict = !m1e1 ? "does not agree" : like_paper ? "agrees" : "partly";
  return c;
}

Claim claim_fixed_gain_alone(const DesignView& v) {
  Claim c{"V-D (diagnostic)",
          "The same fixed-gain claim, with one motor learning at a time (the others' corrections "
          "zero): "
          "is the non-robust case motor 1 of experiment 1?",
          "", ""};
  if (missing(v, {"fixed_gain_alone"}, c)) return c;
  std::ostringstream obs;
  int grows = 0, total = 0;
  bool m1e1 = false;
  for (const auto& e : v.experiments()) {
    for (int m = 1; m <= 3; ++m) {
      const auto y = v.series(e, "fixed_gain_alone", m, &IterationRecord::motor_2);
      if (y.empty()) continue;
      const Growth g = growth_of(y);
      grows += g.grows;
      ++total;
      if (e == v.experiments().front() && m == 1) m1e1 = g.grows;
      obs << e << " m" << m << ": min " << fixed(g.min, 4) << " at k=" << g.kmin << ", last/min "
          << fixed(g.growth, 2) << "; ";
    }
  }
  obs << "grows in " << grows << " of " << total << " when each motor learns alone.";
  c.observed = obs.str();
  c.verdict = m1e1 && grows == 1 ? "agrees" : m1e1 ? "partly" : "does not agree";
  return c;
}

Claim claim_kappa_large_then_decreasing(const DesignView& v) {
  Claim c{
      "V-D",
      "The gains kappa_k are large in the first iterations and decrease as the errors decrease.",
      "", ""};
  if (missing(v, {"adaptive"}, c)) return c;
  const int K = v.iterations();
  int ok = 0, total = 0;
  double dev = 0.0;  // distance from the data-free Kalman sequence
  std::ostringstream obs;
  for (const auto& e : v.experiments()) {
    for (int m = 1; m <= 3; ++m) {
      const auto k = v.series(e, "adaptive", m, &IterationRecord::kappa);
      if (k.size() < 3) continue;
      const bool good = k[0] > kKappaLargeFirst && k.back() < k[1] && k[1] < k[0];
      ok += good;
      ++total;
      obs << e << " m" << m << ": kappa_0 " << fixed(k[0], 3) << ", kappa_1 " << fixed(k[1], 3)
          << ", kappa_" << K - 1 << " " << fixed(k.back(), 3) << "; ";
      const auto free = free_kappa(v, e, m);
      for (std::size_t i = 0; i < k.size() && i < free.size(); ++i)
        dev = std::max(dev, std::abs(k[i] - free[i]));
    }
  }
  obs << "largest distance from the data-free Kalman sequence of the motor's design: "
      << fixed(dev, 4) << ".";
  c.verdict = verdict_of(ok, total);
  if (c.verdict == "agrees" && dev < kFollowsTolerance) {
    c.verdict = "partly";
    obs << " Large first and decreasing, yes; but the decrease is the data-free recursion (within "
        << kFollowsTolerance << "), not a response to the errors.";
  }
  c.observed = obs.str();
  return c;
}

Claim claim_kappa_differs_per_motor(const DesignView& v) {
  Claim c{"V-D", "The gains kappa_k differ from motor to motor (each follows its own errors).", "",
          ""};
  if (missing(v, {"adaptive"}, c)) return c;
  const std::size_t half = static_cast<std::size_t>(v.iterations() / 2);
  int differs = 0, total = 0;
  std::ostringstream obs;
  for (const auto& e : v.experiments()) {
    double lo = 1.0, hi = 0.0, flo = 1.0, fhi = 0.0;
    for (int m = 1; m <= 3; ++m) {
      const double mk = mean_tail(v.series(e, "adaptive", m, &IterationRecord::kappa), half);
      const double fk = mean_tail(free_kappa(v, e, m), half);
      lo = std::min(lo, mk);
      hi = std::max(hi, mk);
      flo = std::min(flo, fk);
      fhi = std::max(fhi, fk);
    }
    const bool d = (hi - lo) - (fhi - flo) > kKappaSpread;
    differs += d;
    ++total;
    obs << e << ": mean kappa over k >= " << half << " from " << fixed(lo, 4) << " to "
        << fixed(hi, 4) << " over the motors (spread " << fixed(hi - lo, 4)
        << "; data-free sequences' spread " << fixed(fhi - flo, 4) << "); ";
  }
  obs << "spread beyond the data-free one by more than " << kKappaSpread << " in " << differs
      << " of " << total << " experiments.";
  c.observed = obs.str();
  c.verdict = verdict_of(differs, total);
  return c;
}

Claim claim_motor1_slower_higher_kappa(const DesignView& v) {
  Claim c{"V-D",
          "In experiment 1 the error of motor 1 decreases more slowly than for the other motors "
          "and its kappa_k "
          "keeps a higher value.",
          "", ""};
  if (missing(v, {"adaptive"}, c)) return c;
  const int K = v.iterations();
  std::ostringstream obs;
  const std::string e = v.experiments().front();
  const std::size_t half = static_cast<std::size_t>(K / 2);
  std::array<double, 3> kt{}, drop{};
  for (int m = 1; m <= 3; ++m) {
    const auto mm = static_cast<std::size_t>(m - 1);
    const auto k = v.series(e, "adaptive", m, &IterationRecord::kappa);
    const auto y = v.series(e, "adaptive", m, &IterationRecord::motor_2);
    kt[mm] = mean_tail(k, half);
    drop[mm] = y.empty() ? kNan : y.back() / y.front();
    obs << "m" << m << ": mean kappa over k >= " << half << " = " << fixed(kt[mm], 4) << ", |y_"
        << K - 1 << "|_2/|y_0|_2 = " << fixed(drop[mm], 3) << "; ";
  }
  const bool higher = kt[0] > kt[1] + kKappaHigherMargin && kt[0] > kt[2] + kKappaHigherMargin;
  const bool slower = drop[0] > drop[1] && drop[0] > drop[2];
  obs << "motor 1 kappa clearly higher (by > " << kKappaHigherMargin
      << "): " << (higher ? "yes" : "no")
      << "; motor 1 error decreases slowest: " << (slower ? "yes" : "no") << ".";
  c.observed = obs.str();
  c.verdict = higher && slower ? "agrees" : (higher || slower) ? "partly" : "does not agree";
  return c;
}

Claim claim_kappa_lower_limit(const DesignView& v) {
  Claim c{"V-C, II-D (17)",
          "With the design values p_inf = 5.5e-6 and kappa_inf = 0.10, a lower limit for kappa_k.",
          "", ""};
  if (missing(v, {"adaptive"}, c)) return c;
  const int K = v.iterations();
  double lo = 1.0, hi = 0.0, below = 0.0;
  double kt_lo = 1.0, kt_hi = 0.0, kp_lo = 1.0, kp_hi = 0.0, pt_lo = kNan, pt_hi = kNan;
  bool matches = true;
  for (const auto& e : v.experiments()) {
    for (int m = 1; m <= 3; ++m) {
      const auto k = v.series(e, "adaptive", m, &IterationRecord::kappa);
      if (k.empty()) continue;
      const AxisDesign& a = v.design().axis(e, m);
      const double k_true = kappa_infinity(a.r_n, a.r_delta_d);
      const double p_print = p_infinity_as_printed(a.r_n, a.r_delta_d);
      const double k_print = p_print / (p_print + a.r_n);
      const double p_true = p_infinity(a.r_n, a.r_delta_d);
      kt_lo = std::min(kt_lo, k_true);
      kt_hi = std::max(kt_hi, k_true);
      kp_lo = std::min(kp_lo, k_print);
      kp_hi = std::max(kp_hi, k_print);
      pt_lo = std::isnan(pt_lo) ? p_true : std::min(pt_lo, p_true);
      pt_hi = std::isnan(pt_hi) ? p_true : std::max(pt_hi, p_true);
      matches = matches && std::abs(k_true - paper::kappa_infinity_stated) < kKappaInfMatch;
      for (double x : k) below = std::max(below, k_true - x);
      lo = std::min(lo, k.back());
      hi = std::max(hi, k.back());
    }
  }
  auto range = [](double a, double b, int d) {
    return a == b || fixed(a, d) == fixed(b, d) ? fixed(a, d)
                                                : "[" + fixed(a, d) + ", " + fixed(b, d) + "]";
  };
  auto srange = [](double a, double b) {
    return num(a) == num(b) ? num(a) : "[" + num(a) + ", " + num(b) + "]";
  };
  std::ostringstream obs;
  obs << "Design r_n, r_Delta_d give, by the fixed point of the recursion, p_inf = "
      << srange(pt_lo, pt_hi) << ", kappa_inf = " << range(kt_lo, kt_hi, 3)
      << "; (17) as printed would give kappa_inf = " << range(kp_lo, kp_hi, 3)
      << ". Simulated kappa_" << K - 1 << " in [" << fixed(lo, 3) << ", " << fixed(hi, 3)
      << "]; kappa_k below the fixed point's kappa_inf by at most " << num(std::max(below, 0.0))
      << ".";
  const bool holds = below <= kLowerLimitSlack;
  if (holds && !matches)
    obs << " A lower limit, yes, but not at the stated 0.10 for these design values.";
  c.observed = obs.str();
  c.verdict = holds && matches ? "agrees" : holds ? "partly" : "does not agree";
  return c;
}

Claim claim_large_r_delta_d(const DesignView& v) {
  Claim c{"V-D, IV-A",
          "A too large r_Delta_d dominates r_Delta,k: the algorithm loses its adaptivity and "
          "kappa_k decreases like "
          "1/(k+1).",
          "", ""};
  if (missing(v, {"adaptive", "adaptive_large_rdd"}, c)) return c;
  const double factor = v.design().large_r_delta_d_factor;
  double dev_inv = 0.0, dev_kal = 0.0, dev_design = 0.0, data_ratio = 0.0;
  double klo = 1.0, khi = 0.0, rlo = kNan, rhi = kNan;
  for (const auto& e : v.experiments()) {
    for (int m = 1; m <= 3; ++m) {
      const AxisDesign& a = v.design().axis(e, m);
      const auto kl = v.series(e, "adaptive_large_rdd", m, &IterationRecord::kappa);
      const auto kd = v.series(e, "adaptive", m, &IterationRecord::kappa);
      const auto rd = v.series(e, "adaptive", m, &IterationRecord::r_delta);
      const auto kal_large = free_kappa(v, e, m, factor);
      const auto kal_design = free_kappa(v, e, m);
      for (std::size_t k = 0; k < kl.size() && k < kal_large.size(); ++k) {
        dev_inv = std::max(dev_inv, std::abs(kl[k] - 1.0 / static_cast<double>(k + 1)));
        dev_kal = std::max(dev_kal, std::abs(kl[k] - kal_large[k]));
      }
      for (std::size_t k = 0; k < kd.size() && k < kal_design.size(); ++k) {
        dev_design = std::max(dev_design, std::abs(kd[k] - kal_design[k]));
      }
      for (std::size_t k = 1; k < rd.size(); ++k)
        data_ratio = std::max(data_ratio, (rd[k] - a.r_delta_d) / a.r_delta_d);
      const double kinf = kappa_infinity(a.r_n, factor * a.r_delta_d);
      klo = std::min(klo, kinf);
      khi = std::max(khi, kinf);
      rlo = std::isnan(rlo) ? factor * a.r_delta_d : std::min(rlo, factor * a.r_delta_d);
      rhi = std::isnan(rhi) ? factor * a.r_delta_d : std::max(rhi, factor * a.r_delta_d);
    }
  }
  std::ostringstream obs;
  obs << "With r_Delta_d = "
      << (num(rlo) == num(rhi) ? num(rlo) : "[" + num(rlo) + ", " + num(rhi) + "]") << " ("
      << num(factor) << "x the design's): kappa_k levels at "
      << (fixed(klo, 3) == fixed(khi, 3) ? fixed(klo, 3) : fixed(klo, 3) + "-" + fixed(khi, 3))
      << "; max |kappa_k - 1/(k+1)| = " << fixed(dev_inv, 3)
      << ", max |kappa_k - data-free Kalman sequence| = " << fixed(dev_kal, 4)
      << ". With the design's r_Delta_d the adaptive kappa_k stays within " << fixed(dev_design, 4)
      << " of the data-free sequence; the data term |G Delta_G du|^2/(n-1) reaches at most "
      << num(data_ratio) << " x r_Delta_d for k >= 1"
      << (data_ratio < 1.0 ? ", so r_Delta_d dominates already." : ".");
  c.observed = obs.str();
  c.verdict = dev_inv < kFollowsTolerance   ? "agrees"
              : dev_kal < kFollowsTolerance ? "partly"
                                            : "does not agree";
  return c;
}

Claim claim_no_arm_side_improvement(const DesignView& v) {
  Claim c{
      "V-D",
      "No improvement can be shown on the arm side (the ILC sees only motor-side measurements).",
      "", ""};
  if (missing(v, {"adaptive"}, c)) return c;
  const int K = v.iterations();
  std::ostringstream obs;
  // Only where the motor side improves does the claim say something: a motor whose error does
  // not go down cannot show an arm-side improvement for the reason the paper gives.
  int no_gain = 0, stalls = 0, improved = 0, total = 0;
  for (const auto& e : v.experiments()) {
    for (int m = 1; m <= 3; ++m) {
      const auto y = v.series(e, "adaptive", m, &IterationRecord::motor_2);
      const auto a = v.series(e, "adaptive", m, &IterationRecord::arm_2);
      if (y.size() < 2) continue;
      const double ry = y.back() / y.front();
      const double ra = a.back() / a.front();
      const double ra1 = a.back() / a[1];
      ++total;
      obs << e << " m" << m << ": motor " << fixed(ry, 2) << ", arm " << fixed(ra, 2)
          << " (arm from k=1: " << fixed(ra1, 2) << ")"
          << (ry > kArmNoGain ? " motor side not improved" : "") << "; ";
      if (ry > kArmNoGain) continue;
      ++improved;
      no_gain += ra > kArmNoGain;
      stalls += ra1 > kArmNoGain;
    }
  }
  for (const auto& e : v.experiments()) {
    const auto p = v.paths(e, "adaptive");
    if (p.empty()) continue;
    obs << e << " path error max " << fixed(p.front()->max_mm, 3) << " mm at k=0, "
        << fixed(p.back()->max_mm, 3) << " mm at k=" << p.back()->iteration << "; ";
  }
  obs << "(ratios of |.|_2 at k=" << K - 1
      << " to k=0, adaptive ILC; \"no improvement\" = ratio above " << kArmNoGain
      << "); the motor side improves on " << improved << " of " << total << ".";
  if (improved > 0 && no_gain != improved && stalls == improved) {
    obs << " Where the motor side improves, the arm side gains only in the first iteration(s) and "
           "not after k = 1 (ratio from k = 1 above "
        << kArmNoGain
        << "): the gearbox deflection under the inertial torques is invisible to the motor-side "
           "measurement.";
  }
  c.observed = obs.str();
  c.verdict = improved == 0         ? "not evaluable"
              : no_gain == improved ? "agrees"
              : stalls == improved  ? "partly"
                                    : "does not agree";
  return c;
}

Claim claim_adaptive_beats_traditional(const DesignView& v) {
  Claim c{"VI",
          "The adaptive model-based ILC gives a better result than the traditional ILC with "
          "constant gain.",
          "", ""};
  if (missing(v, {"adaptive", "traditional"}, c)) return c;
  std::ostringstream obs;
  int wins = 0, total = 0;
  for (const auto& e : v.experiments()) {
    for (int m = 1; m <= 3; ++m) {
      const auto ya = v.series(e, "adaptive", m, &IterationRecord::motor_2);
      const auto yt = v.series(e, "traditional", m, &IterationRecord::motor_2);
      if (ya.empty() || yt.empty()) continue;
      wins += ya.back() < yt.back();
      ++total;
      obs << e << " m" << m << ": " << fixed(ya.back(), 4) << " vs " << fixed(yt.back(), 4) << "; ";
    }
  }
  obs << "(|y_" << v.iterations() - 1 << "|_2, adaptive vs traditional); adaptive lower in " << wins
      << " of " << total << ".";
  c.observed = obs.str();
  c.verdict = verdict_of(wins, total);
  return c;
}

const CheckRecord* find_check(const ComparisonResult& r, const std::string& design,
                              const std::string& experiment, const std::string& algorithm,
                              int motor) {
  for (const CheckRecord& c : r.checks) {
    if (c.design == design && c.experiment == experiment && c.algorithm == algorithm &&
        c.motor == motor)
      return &c;
  }
  return nullptr;
}

Claim claim_check_predicts_divergence(const DesignView& v) {
  Claim c{"check (issue 10)",
          "`ilc check` of the identified model with the simulated true loop as --plant predicts "
          "which fixed-gain and traditional runs diverge (rho >= 1 = diverges).",
          "", ""};
  const ComparisonResult& r = v.result();
  std::ostringstream obs;
  int hits = 0, total = 0;
  // The check is of one motor with the other two at u = 0: fixed_gain_alone is its like for
  // like; fixed_gain and traditional learn on all three motors at once (coupled axes).
  const std::array<std::pair<const char*, const char*>, 3> runs = {
      std::pair{"fixed_gain_alone", "fixed_gain"}, std::pair{"fixed_gain", "fixed_gain"},
      std::pair{"traditional", "traditional"}};
  for (const auto& [run, check] : runs) {
    if (!v.has(run)) continue;
    int n = 0, predicted = 0, diverged = 0, right = 0;
    std::string wrong;
    for (const auto& e : v.experiments()) {
      for (int m = 1; m <= 3; ++m) {
        const CheckRecord* rec = find_check(r, v.design().name, e, check, m);
        const auto y = v.series(e, run, m, &IterationRecord::motor_2);
        if (!rec || y.empty()) continue;
        const bool pred = !rec->report.converges();
        const Growth g = growth_of(y);
        ++n;
        predicted += pred;
        diverged += g.grows;
        if (pred == g.grows) {
          ++right;
        } else {
          wrong += (wrong.empty() ? "" : ", ") + e + " m" + std::to_string(m) + " (rho " +
                   fixed(rec->report.rho, 3) + ", last/min " + fixed(g.growth, 2) + ")";
        }
      }
    }
    if (n == 0) continue;
    hits += right;
    total += n;
    obs << run << ": check says diverges on " << predicted << " of " << n
        << ", the simulation's error grows (last/min > " << kGrowthFactor << ") on " << diverged
        << ", right on " << right << " of " << n << (wrong.empty() ? "" : "; wrong on " + wrong)
        << ". ";
  }
  if (total == 0) {
    c.observed = "not evaluated: no check records or no fixed-gain / traditional runs.";
    c.verdict = r.checks.empty() ? "not run" : "not evaluable";
    return c;
  }
  obs << "Right on " << hits << " of " << total << ".";
  c.observed = obs.str();
  c.verdict = verdict_of(hits, total);
  return c;
}

Claim claim_mimo_lowers_coupling_floor(const DesignView& v) {
  Claim c{"beyond the paper (issue 15)",
          "Learning the three motors jointly on the identified 3 x 3 model lowers the floor the "
          "decentralised adaptive ILC reaches on the coupled axes 2 and 3.",
          "", ""};
  if (missing(v, {"adaptive", "adaptive_mimo"}, c)) return c;
  std::ostringstream obs;
  int falls = 0, rises = 0, total = 0;
  for (const auto& e : v.experiments()) {
    for (int m = 2; m <= 3; ++m) {
      const auto yd = v.series(e, "adaptive", m, &IterationRecord::motor_2);
      const auto ym = v.series(e, "adaptive_mimo", m, &IterationRecord::motor_2);
      if (yd.empty() || ym.empty()) continue;
      const double ratio = ym.back() / yd.back();
      // A run whose error grows has no floor: a lower last value then does not count.
      const bool grows = growth_of(ym).grows;
      ++total;
      falls += ratio < kMimoFloorFalls && !grows;
      rises += ratio > 1.0 / kMimoFloorFalls;
      obs << e << " m" << m << ": " << fixed(yd.back(), 4) << " -> " << fixed(ym.back(), 4) << " (x"
          << fixed(ratio, 2) << (grows ? ", the MIMO run grows" : "");
      const auto ya = v.series(e, "adaptive_alone", m, &IterationRecord::motor_2);
      if (!ya.empty()) obs << "; adaptive alone " << fixed(ya.back(), 4);
      const auto yf = v.series(e, "fixed_gain_alone", m, &IterationRecord::motor_2);
      if (!yf.empty()) obs << "; fixed gain alone " << fixed(yf.back(), 4);
      obs << "); ";
    }
  }
  if (total == 0) {
    c.observed = "not evaluated: no records of motors 2 and 3.";
    c.verdict = "not evaluable";
    return c;
  }
  obs << "final |y|_2 decentralised -> MIMO: below x" << kMimoFloorFalls << " on " << falls
      << " of " << total << ", above x" << fixed(1.0 / kMimoFloorFalls, 2) << " on " << rises
      << ".";
  c.observed = obs.str();
  c.verdict = verdict_of(falls, total);
  return c;
}

std::vector<Claim> evaluate_claims(const ComparisonResult& result, const std::string& design) {
  const DesignView v(result, design);
  return {claim_adaptive_transient(v),      claim_fixed_gain_not_robust(v),
          claim_fixed_gain_alone(v),        claim_kappa_large_then_decreasing(v),
          claim_kappa_differs_per_motor(v), claim_motor1_slower_higher_kappa(v),
          claim_kappa_lower_limit(v),       claim_large_r_delta_d(v),
          claim_no_arm_side_improvement(v), claim_adaptive_beats_traditional(v)};
}

}  // namespace ilc::robot
