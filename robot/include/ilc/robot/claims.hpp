// The claims of the paper (Sections V-C, V-D, IV-A, II-D and VI) checked against one design's
// runs of the simulated experiment. One function per claim, each with named thresholds, each
// reading only the result it is given (the design values, iterations and gear ratio of the run
// it reports), so that it can be tested on a hand-built result.
#pragma once

#include <string>
#include <vector>

#include "ilc/robot/experiment.hpp"

namespace ilc::robot {

/// One claim of the paper beside what the simulation shows.
struct Claim {
  std::string section;   ///< "V-D", "II-D", ...
  std::string claim;     ///< the paper's statement, short
  std::string observed;  ///< what the simulation shows, with numbers
  std::string verdict;   ///< "agrees", "partly", "does not agree", "not run", "not evaluable"
};

/// The thresholds of the verdicts, with what they mean.
namespace claim_thresholds {
/// |y|_2 last/min above this (with the minimum before the last iteration) = the error grows.
inline constexpr double kGrowthFactor = 1.5;
/// The paper's fixed-gain divergence of motor 1, exp 1 starts "after 6-7 iterations": the
/// minimum of |y_k|_2 at k in [kPaperGrowthFirst, kPaperGrowthLast] counts as that.
inline constexpr int kPaperGrowthFirst = 5;
inline constexpr int kPaperGrowthLast = 8;
/// kappa_0 above this = "large in the first iterations".
inline constexpr double kKappaLargeFirst = 0.9;
/// max_k |kappa_k - data-free Kalman kappa_k| below this = kappa_k follows the data-free
/// sequence (the adaptation is idle); also the tolerance of "decreases like 1/(k+1)".
inline constexpr double kFollowsTolerance = 0.05;
/// A motor's mean kappa over the second half above the others' by more than this = "higher".
inline constexpr double kKappaHigherMargin = 0.01;
/// Spread of the motors' mean kappa over the second half beyond the data-free sequences' own
/// spread by more than this = "kappa_k differs per motor".
inline constexpr double kKappaSpread = 0.01;
/// kappa_k may fall below the design's kappa_inf by at most this and still respect the limit.
inline constexpr double kLowerLimitSlack = 1e-3;
/// Issue 15 (beyond the paper): the final |y|_2 of the MIMO adaptive run below this fraction of
/// the decentralised adaptive run's = the coupling floor falls on that motor; above
/// 1 / kMimoFloorFalls = it rises.
inline constexpr double kMimoFloorFalls = 0.8;
/// |kappa_inf - 0.10| below this = the design has the stated kappa_inf.
inline constexpr double kKappaInfMatch = 0.005;
/// Arm-side |.|_2 last/first above this = "no improvement" on the arm side.
inline constexpr double kArmNoGain = 0.9;
}  // namespace claim_thresholds

/// The records of one design of a result, by experiment, algorithm and motor.
class DesignView {
 public:
  /// Throws InvalidArgument when the result has no design of that name.
  DesignView(const ComparisonResult& result, const std::string& design);
  const ComparisonResult& result() const { return *result_; }
  const DesignValues& design() const { return *design_; }
  /// The experiments of the result, in order ("exp1", "exp2").
  const std::vector<std::string>& experiments() const { return experiments_; }
  int iterations() const { return result_->options.iterations; }
  /// Whether the result holds records of `algorithm` for this design.
  bool has(const std::string& algorithm) const;
  /// The field of the records of (experiment, algorithm, motor), in iteration order; empty
  /// when there are none.
  std::vector<double> series(const std::string& experiment, const std::string& algorithm, int motor,
                             double IterationRecord::*field) const;
  /// The path records of (experiment, algorithm), in iteration order.
  std::vector<const PathRecord*> paths(const std::string& experiment,
                                       const std::string& algorithm) const;

 private:
  const ComparisonResult* result_;
  const DesignValues* design_;
  std::vector<std::string> experiments_;
};

/// Where a per-iteration error series is smallest and how far it has grown from there by the
/// last iteration; it grows when last/min > kGrowthFactor with the minimum before the end.
struct Growth {
  int kmin = 0;
  double min = 0.0;
  double growth = 1.0;
  bool grows = false;
};
Growth growth_of(const std::vector<double>& y);

/// The data-free Kalman sequence kappa_0..kappa_{K-1}: p_0 given, p_{k+1} = p_next(p_k, r_n,
/// r_delta_d), kappa_k = p_k / (p_k + r_n) (Section II-D, r_Delta,k = r_Delta_d).
std::vector<double> data_free_kappa(int K, double p0, double r_n, double r_delta_d);

Claim claim_adaptive_transient(const DesignView& v);           ///< V-D: best transient
Claim claim_fixed_gain_not_robust(const DesignView& v);        ///< V-D: kappa = 0.99
Claim claim_fixed_gain_alone(const DesignView& v);             ///< V-D, one motor at a time
Claim claim_kappa_large_then_decreasing(const DesignView& v);  ///< V-D
Claim claim_kappa_differs_per_motor(const DesignView& v);      ///< V-D
Claim claim_motor1_slower_higher_kappa(const DesignView& v);   ///< V-D, exp 1 motor 1
Claim claim_kappa_lower_limit(const DesignView& v);            ///< V-C, II-D (17)
Claim claim_large_r_delta_d(const DesignView& v);              ///< V-D, IV-A
Claim claim_no_arm_side_improvement(const DesignView& v);      ///< V-D
Claim claim_adaptive_beats_traditional(const DesignView& v);   ///< VI

/// The check record of (design, experiment, algorithm, motor), or nullptr.
const CheckRecord* find_check(const ComparisonResult& r, const std::string& design,
                              const std::string& experiment, const std::string& algorithm,
                              int motor);
/// Issue 10, not the paper: whether `ilc check` (rho of the trial-to-trial map of the identified
/// model on the true-loop fit) predicts which fixed-gain (alone and all motors) and traditional
/// runs diverge (growth_of), counted per run; reported in the check section, not in
/// evaluate_claims.
Claim claim_check_predicts_divergence(const DesignView& v);

/// Issue 15, not the paper: whether learning the three motors jointly on the identified 3 x 3
/// model (adaptive_mimo) lowers the floor the decentralised adaptive ILC reaches on the coupled
/// axes 2 and 3 (the final |y|_2 below kMimoFloorFalls times the decentralised one, and the MIMO
/// run's error not growing by growth_of: a growing run has no floor), counted per
/// experiment and motor 2, 3; beside it the final |y|_2 of the adaptive and the fixed gain with
/// that motor learning alone. Reported in the MIMO section, not in evaluate_claims.
Claim claim_mimo_lowers_coupling_floor(const DesignView& v);

/// Every claim of the paper above (not the check), in report order, for the design `design`.
std::vector<Claim> evaluate_claims(const ComparisonResult& result, const std::string& design);

}  // namespace ilc::robot
