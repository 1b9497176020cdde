#include "ilc/robot/experiment.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ilc/algorithms.hpp>
#include <ilc/analysis.hpp>
#include <ilc/butterworth.hpp>
#include <ilc/design.hpp>
#include <ilc/excitation.hpp>
#include <ilc/lq.hpp>
#include <ilc/mimo_algorithms.hpp>
#include <ilc/mimo_lq.hpp>
#include <ilc/noise.hpp>
#include <ilc/operators.hpp>
#include <ilc/paper.hpp>
#include <ilc/parallel.hpp>
#include <iomanip>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "ilc/robot/path.hpp"
#include "ilc/robot/simulator.hpp"

namespace ilc::robot {

void ExperimentOptions::validate() const {
  require(iterations >= 1 && iterations <= 1000, "iterations", iterations, "in 1..1000");
  if (out_dir.empty()) throw InvalidArgument("output directory must not be empty");
  if (designs.empty()) throw InvalidArgument("designs: at least one of paper, procedure expected");
  if (algorithms.empty()) throw InvalidArgument("algorithms: at least one algorithm expected");
  require(noise_trials >= 2 && noise_trials <= 100, "noise trials", noise_trials, "in 2..100");
  const IdentificationSettings& id = identification;
  require(id.samples >= 100 && id.samples <= 1000000, "identification samples",
          static_cast<double>(id.samples), "in 100..1000000");
  require(std::isfinite(id.amplitude) && id.amplitude > 0.0, "identification amplitude",
          id.amplitude, "a finite number > 0 rad");
  require(id.min_hold >= 1 && id.min_hold <= id.max_hold, "identification min_hold", id.min_hold,
          "in 1..max_hold");
  require(id.rest >= 0 && 2 * static_cast<Eigen::Index>(id.rest) + 10 <= id.samples,
          "identification rest", id.rest, "in 0..(samples - 10) / 2");
  const DesignOverrides& o = overrides;  // one check per value (ilc/types.hpp)
  if (o.r_n) require_positive(*o.r_n, "r_n");
  if (o.r_delta_d) require_positive(*o.r_delta_d, "r_delta_d");
  if (o.zeta) require_positive(*o.zeta, "zeta");
  if (o.delta_g) require_positive(*o.delta_g, "delta_g");
  if (o.p0) require_positive(*o.p0, "p0");
  if (o.cutoff) require_in(*o.cutoff, "cutoff", open(0.0), open(1.0), "as a fraction of Nyquist");
  if (o.q_cutoff) {
    require_in(*o.q_cutoff, "q_cutoff", open(0.0), open(1.0), "as a fraction of Nyquist");
  }
  if (o.kappa_inf) require_in(*o.kappa_inf, "kappa_inf", open(0.0), open(1.0));
  if (o.kappa) require_in(*o.kappa, "kappa", open(0.0), closed(1.0));
  if (o.l_gain) require_positive(*o.l_gain, "l_gain");
  if (o.l_shift)
    require(*o.l_shift >= 0 && *o.l_shift <= 1000, "l_shift", *o.l_shift, "in 0..1000");
  if (encoder_noise) require_non_negative(*encoder_noise, "encoder noise");
  true_loop.validate();
}

std::string design_name(DesignKind d) { return d == DesignKind::paper ? "paper" : "procedure"; }

const AxisDesign& DesignValues::axis(const std::string& experiment, int motor) const {
  for (const AxisDesign& a : axes) {
    if (a.experiment == experiment && a.motor == motor) return a;
  }
  throw std::out_of_range("design " + name + " has no values for " + experiment + " motor " +
                          std::to_string(motor));
}

double DesignValues::group_r_delta_d(const std::string& experiment) const {
  double sum = 0.0;
  for (int m = 1; m <= kAxes; ++m) sum += axis(experiment, m).r_delta_d;
  return sum / kAxes;
}

std::vector<Algorithm> all_algorithms() {
  return {Algorithm::adaptive,         Algorithm::fixed_gain,
          Algorithm::traditional,      Algorithm::adaptive_large_r_delta_d,
          Algorithm::fixed_gain_alone, Algorithm::adaptive_alone,
          Algorithm::adaptive_mimo,    Algorithm::fixed_gain_mimo};
}

Algorithm algorithm_from_name(const std::string& name) {
  for (Algorithm a : all_algorithms()) {
    if (algorithm_name(a) == name) return a;
  }
  throw InvalidArgument(
      "algorithm '" + name +
      "' unknown: expected adaptive, fixed_gain, traditional, adaptive_large_rdd, "
      "fixed_gain_alone, adaptive_alone, adaptive_mimo or fixed_gain_mimo");
}

std::vector<ExperimentCase> paper_experiments() {
  return {{"exp1", {1.300, 0.100, 0.660}, 0.100}, {"exp2", {0.600, 0.250, 0.800}, 0.250}};
}

std::string algorithm_name(Algorithm a) {
  switch (a) {
    case Algorithm::adaptive:
      return "adaptive";
    case Algorithm::fixed_gain:
      return "fixed_gain";
    case Algorithm::traditional:
      return "traditional";
    case Algorithm::adaptive_large_r_delta_d:
      return "adaptive_large_rdd";
    case Algorithm::fixed_gain_alone:
      return "fixed_gain_alone";
    case Algorithm::adaptive_alone:
      return "adaptive_alone";
    case Algorithm::adaptive_mimo:
      return "adaptive_mimo";
    case Algorithm::fixed_gain_mimo:
      return "fixed_gain_mimo";
  }
  return "unknown";
}

namespace {

// splitmix64: independent, reproducible seeds per (run seed, experiment, trial).
std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}
std::uint64_t seed_for(std::uint64_t seed, int experiment, int trial) {
  return mix(mix(seed) ^ mix(static_cast<std::uint64_t>(experiment) * 1000003ULL +
                             static_cast<std::uint64_t>(trial)));
}
// Trial numbers of the seeds: learning trials use k itself, the others start here.
constexpr int kNoiseTrialSeeds = 3000;
constexpr int kIdentificationNoiseSeeds = 1000;
constexpr int kIdentificationInputSeeds = 2000;
constexpr int kTrueLoopNoiseSeed = 4000;         // every true-loop trial of an experiment: one seed
constexpr int kTrueLoopInputSeeds = 5000;        // + 100 motor + trial
constexpr int kGroupIdentificationSeed = 6000;   // the 3 x 3 identification trial: noise, ...
constexpr int kGroupInputSeed = 6001;            // ... its excitation
constexpr int kGroupValidationSeed = 6002;       // the validation trial: noise, ...
constexpr int kGroupValidationInputSeed = 6003;  // ... its excitation

bool is_mimo(Algorithm a) {
  return a == Algorithm::adaptive_mimo || a == Algorithm::fixed_gain_mimo;
}

// Everything one experiment needs, shared read-only by the runs once built.
struct Prepared {
  ExperimentCase spec;
  Vector3 q0;
  MotorReference reference;
  std::array<TransferFunction, kAxes> design_model{
      TransferFunction::gain(1.0), TransferFunction::gain(1.0), TransferFunction::gain(1.0)};
  CaseInfo info;
  std::vector<IdentifiedModel> models;
  std::array<NoiseEstimate, kAxes> noise{};  ///< from repeated trials (procedure design only)
  std::vector<TrueLoop> true_loops;          ///< per motor
  std::optional<IdentifiedGroup> group;      ///< the 3 x 3 model
};

struct Progress {
  std::mutex mutex;
  int done = 0;
  int total = 0;
  std::function<void(const std::string&)> sink;
  void tick(const std::string& what) {
    std::lock_guard<std::mutex> lock(mutex);
    ++done;
    if (sink) {
      std::ostringstream s;
      s << "[" << done << "/" << total << "] " << what;
      sink(s.str());
    }
  }
};

double norm_inf(const Vector& v) { return v.size() ? v.cwiseAbs().maxCoeff() : 0.0; }

// The excitation of all three motors at once: ilc::excitation_group's steps (the same random
// hold lengths on every motor, levels orthogonal between the motors and to the constant), peak
// `amplitude`, `rest` zero samples at both ends as the SISO trials have (zeros change neither
// the orthogonality nor the zero mean). The holds are h .. 2h samples with h chosen so that the
// mean hold 1.5 h is that of the SISO steps, (min_hold + max_hold) / 2.
Matrix group_excitation(const IdentificationSettings& id, std::uint64_t seed) {
  const int h = std::max(1, static_cast<int>(std::ceil((id.min_hold + id.max_hold) / 3.0)));
  ExcitationOptions e;
  e.samples = id.samples - 2 * static_cast<Eigen::Index>(id.rest);
  e.amplitude = id.amplitude;
  e.kind = ExcitationKind::steps;
  e.band = 1.0 / (static_cast<double>(h) - 0.5);  // ceil(1 / band) = h exactly
  e.seed = seed;
  Matrix u = Matrix::Zero(id.samples, kAxes);
  u.middleRows(id.rest, e.samples) = excitation_group(e, kAxes);
  return u;
}

Matrix measured_matrix(const TrialOutput& out) {
  Matrix y(out.measured[0].size(), kAxes);
  for (int i = 0; i < kAxes; ++i) y.col(i) = out.measured[static_cast<std::size_t>(i)];
  return y;
}

TrialOutput run_group_trial(ArmSimulator& sim, const MotorReference& ref, const Matrix& u,
                            std::uint64_t seed) {
  std::array<Vector, kAxes> us;
  for (int i = 0; i < kAxes; ++i) us[static_cast<std::size_t>(i)] = u.col(i);
  return sim.run(ref, us, seed);
}

// 100 (1 - |y - y_hat| / |y - mean y|) per column.
std::array<double, kAxes> fit_percent(const Matrix& y, const Matrix& y_hat) {
  std::array<double, kAxes> out{};
  for (int i = 0; i < kAxes; ++i) {
    const Vector c = y.col(i).array() - y.col(i).mean();
    out[static_cast<std::size_t>(i)] = 100.0 * (1.0 - (y.col(i) - y_hat.col(i)).norm() / c.norm());
  }
  return out;
}

std::array<double, kAxes> rms_error(const Matrix& y, const Matrix& y_hat) {
  std::array<double, kAxes> out{};
  for (int i = 0; i < kAxes; ++i) {
    out[static_cast<std::size_t>(i)] =
        std::sqrt((y.col(i) - y_hat.col(i)).squaredNorm() / static_cast<double>(y.rows()));
  }
  return out;
}

Matrix simulate(const TransferMatrix& G, const Matrix& u) {
  const Eigen::Index n = u.rows();
  const Vector stacked_u = Eigen::Map<const Vector>(u.data(), u.size());
  const Vector y = G.filter(stacked_u, n);
  return stacked(y, n);
}

IdentifiedGroup identify_group(ArmSimulator& sim, const MotorReference& hold,
                               const IdentificationSettings& id, std::uint64_t seed, int index,
                               const std::vector<IdentifiedModel>& siso) {
  const Matrix u = group_excitation(id, seed_for(seed, index, kGroupInputSeed));
  const Matrix y = measured_matrix(
      run_group_trial(sim, hold, u, seed_for(seed, index, kGroupIdentificationSeed)));
  const Matrix vu = group_excitation(id, seed_for(seed, index, kGroupValidationInputSeed));
  const Matrix vy =
      measured_matrix(run_group_trial(sim, hold, vu, seed_for(seed, index, kGroupValidationSeed)));

  // Every candidate order on the identification trial, judged on the validation trial.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::optional<MimoArxResult>> fits;
  std::vector<GroupOrderCandidate> orders;
  for (int order = 1; order <= kGroupMaxOrder; ++order) {
    GroupOrderCandidate c;
    c.order = order;
    c.validation_fit.fill(nan);
    c.mean_validation_fit = nan;
    try {
      fits.emplace_back(
          identify_mimo_arx(u, y, MimoArxOrders::uniform(ArxOrders{order, order, 1})));
    } catch (const InvalidArgument& e) {
      fits.emplace_back(std::nullopt);
      c.reason = std::string("not identified: ") + e.what();
      orders.push_back(c);
      continue;
    }
    const TransferMatrix& G = fits.back()->model;
    for (int i = 0; i < kAxes && c.reason.empty(); ++i) {
      const ModelSummary s = summarize_model(G(i, i));
      if (!s.stable) {
        c.reason = "unstable: A_" + std::to_string(i + 1) + " has a pole of modulus " +
                   format_value(std::abs(s.poles.front()));
      }
    }
    if (c.reason.empty()) {
      c.validation_fit = fit_percent(vy, simulate(G, vu));
      c.mean_validation_fit =
          (c.validation_fit[0] + c.validation_fit[1] + c.validation_fit[2]) / kAxes;
      c.usable = std::isfinite(c.mean_validation_fit);
      if (!c.usable) c.reason = "validation fit not finite";
    }
    orders.push_back(c);
  }
  const int chosen = choose_group_order(orders);
  IdentifiedGroup g{"",
                    *fits[static_cast<std::size_t>(chosen - 1)],
                    chosen,
                    std::move(orders),
                    Eigen::Matrix3d::Zero(),
                    u,
                    y,
                    vu,
                    vy,
                    {},
                    {},
                    {},
                    {}};
  const TransferMatrix& G = g.fit.model;
  // Peak gains over a grid on [0, pi].
  Eigen::Matrix3d peak = Eigen::Matrix3d::Zero();
  for (int w = 0; w < kPeakGrid; ++w) {
    const double omega = std::numbers::pi * w / (kPeakGrid - 1);
    peak = peak.cwiseMax(G.frequency_response(omega).cwiseAbs());
  }
  for (int i = 0; i < kAxes; ++i) g.peak_ratio.row(i) = peak.row(i) / peak(i, i);

  std::vector<TransferFunction> diag;
  for (const IdentifiedModel& m : siso) diag.push_back(m.model.transfer_function());
  const TransferMatrix D = TransferMatrix::diagonal(diag);
  g.mimo_fit = fit_percent(g.validation_y, simulate(G, g.validation_u));
  g.siso_fit = fit_percent(g.validation_y, simulate(D, g.validation_u));
  g.mimo_prediction_rms =
      rms_error(g.validation_y, one_step_prediction(G, g.validation_u, g.validation_y));
  g.siso_prediction_rms =
      rms_error(g.validation_y, one_step_prediction(D, g.validation_u, g.validation_y));
  return g;
}

// One experiment: reference, initial state, identification trials and, when `noise_trials` > 0,
// repeated trials with u = 0 for the trial-to-trial variance r_n (Algorithm 1, step 2).
Prepared prepare(const RobotModel& robot, const ExperimentCase& spec, int index,
                 const ExperimentOptions& options, const IdentificationSettings& id,
                 const ServoDesign& servo, const EncoderSpec& encoder, int noise_trials,
                 Progress& progress) {
  Prepared p;
  p.spec = spec;
  DataPtr scratch = make_data(robot);
  const Vector3 p1(spec.p1[0], spec.p1[1], spec.p1[2]);
  // Start from the elbow-up configuration of the arm (lower arm tilted forward).
  p.q0 =
      inverse_kinematics(robot, scratch.get(), p1, Vector3(std::atan2(p1.y(), p1.x()), 0.3, 0.0));
  PathMotion motion;
  motion.p1 = p1;
  motion.speed = spec.speed;
  motion.sample_time = servo.sample_time;
  p.reference = motor_reference(
      robot, scratch.get(), make_reference(robot, scratch.get(), PlanarPath::fig4(), motion, p.q0));
  const Eigen::Index n = p.reference.samples();

  CaseInfo& info = p.info;
  info.name = spec.name;
  info.samples = n;
  info.duration = static_cast<double>(n - 1) * servo.sample_time;
  set_rigid_pose(robot, scratch.get(), p.q0);
  mj_forward(robot.model(), scratch.get());
  for (int i = 0; i < kAxes; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    const Axis& a = robot.axis(i);
    const double jl = scratch->qM[robot.model()->dof_Madr[a.link_dof]];
    const double jm = a.rotor_inertia * a.gear_ratio * a.gear_ratio;
    info.q0[ii] = p.q0[i];
    info.link_inertia[ii] = jl;
    info.resonance_hz[ii] =
        std::sqrt(a.stiffness * (1.0 / jl + 1.0 / jm)) / (2.0 * std::numbers::pi);
    info.antiresonance_hz[ii] = std::sqrt(a.stiffness / jl) / (2.0 * std::numbers::pi);
    info.max_motor_speed[ii] = p.reference.omega.row(i).cwiseAbs().maxCoeff();
    info.max_ff_torque[ii] = p.reference.torque.row(i).cwiseAbs().maxCoeff();
  }

  // Identification: one trial per motor, random steps on its position reference while the
  // other two hold, at the experiment's start pose.
  ArmSimulator sim(robot, servo, encoder);
  sim.set_initial_pose(p.q0);
  const MotorReference hold =
      motor_reference(robot, scratch.get(),
                      hold_reference(robot, scratch.get(), p.q0, id.samples, servo.sample_time));
  for (int i = 0; i < kAxes; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    std::array<Vector, kAxes> u;
    u[ii] = random_steps(id.samples, id.amplitude, id.min_hold, id.max_hold, id.rest,
                         seed_for(options.seed, index, kIdentificationInputSeeds + i));
    const TrialOutput out =
        sim.run(hold, u, seed_for(options.seed, index, kIdentificationNoiseSeeds + i));
    IdentifiedModel m;
    m.experiment = spec.name;
    m.motor = i + 1;
    m.model = fit_first_order(u[ii], out.measured[ii]);
    m.paper = paper_model(i + 1);
    p.models.push_back(m);
    p.design_model[ii] = (options.paper_models ? m.paper : m.model).transfer_function();
    progress.tick(spec.name + " identification motor " + std::to_string(i + 1));
  }

  // The 3 x 3 model (issue 15): all three motors excited at once, on the same hold reference,
  // with the SISO identification's amplitude, length and rest, then a validation trial.
  p.group = identify_group(sim, hold, id, options.seed, index, p.models);
  p.group->experiment = spec.name;
  progress.tick(spec.name + " identification of the 3 x 3 model");
  progress.tick(spec.name + " validation of the 3 x 3 model");

  // The trial-to-trial variance: the path's reference with u = 0, repeated with fresh noise.
  if (noise_trials > 0) {
    std::array<std::vector<Vector>, kAxes> trials;
    for (int j = 0; j < noise_trials; ++j) {
      const TrialOutput out =
          sim.run(p.reference, {}, seed_for(options.seed, index, kNoiseTrialSeeds + j));
      for (int i = 0; i < kAxes; ++i)
        trials[static_cast<std::size_t>(i)].push_back(out.measured[static_cast<std::size_t>(i)]);
      progress.tick(spec.name + " repeated trial " + std::to_string(j + 1) + " for r_n");
    }
    for (int i = 0; i < kAxes; ++i) {
      p.noise[static_cast<std::size_t>(i)] =
          estimate_noise_variance(trials[static_cast<std::size_t>(i)]);
    }
  }

  // The true loop of each motor along this path, for `ilc check`: the response of the motor
  // to a PRBS correction u on that motor alone (the other two at u = 0), less the response to
  // u = 0, every trial with the same noise seed so that the encoder noise cancels; noise-free
  // motor angles (motor_true), the measurement error being no part of the loop.
  const TrueLoopSettings& tl = options.true_loop;
  const std::uint64_t noise_seed = seed_for(options.seed, index, kTrueLoopNoiseSeed);
  const TrialOutput base = sim.run(p.reference, {}, noise_seed);
  progress.tick(spec.name + " true loop: trial with u = 0");
  for (int i = 0; i < kAxes; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    std::vector<Vector> us, ys;
    for (int j = 0; j < tl.trials; ++j) {
      std::array<Vector, kAxes> u;
      u[ii] = true_loop_excitation(
          n, tl, seed_for(options.seed, index, kTrueLoopInputSeeds + 100 * i + j));
      const TrialOutput out = sim.run(p.reference, u, noise_seed);
      us.push_back(u[ii]);
      ys.push_back(out.motor_true[ii] - base.motor_true[ii]);
      progress.tick(spec.name + " true loop motor " + std::to_string(i + 1) + " trial " +
                    std::to_string(j + 1));
    }
    TrueLoop t = fit_true_loop(us, ys, tl);
    t.experiment = spec.name;
    t.motor = i + 1;
    p.true_loops.push_back(std::move(t));
  }
  return p;
}

// The design values before the per-axis variances: the paper's, then the user's.
DesignValues base_design(DesignKind kind, const DesignOverrides& o) {
  DesignValues d;
  d.name = design_name(kind);
  d.p0 = o.p0.value_or(paper::p0);
  d.zeta = o.zeta.value_or(paper::zeta);
  d.filter_order = paper::filter_order;
  d.cutoff = o.cutoff.value_or(paper::filter_cutoff);
  d.delta_g = o.delta_g.value_or(paper::delta_g);
  d.kappa = o.kappa.value_or(paper::fixed_kappa);
  d.kappa_inf_target = kind == DesignKind::procedure
                           ? o.kappa_inf.value_or(paper::kappa_infinity_stated)
                           : std::numeric_limits<double>::quiet_NaN();
  d.l_gain = o.l_gain.value_or(paper::l_gain);
  d.l_shift = o.l_shift.value_or(paper::l_shift);
  d.q_cutoff = o.q_cutoff.value_or(paper::filter_cutoff);
  return d;
}

// r_n and r_Delta_d per experiment and motor.
void axis_designs(DesignValues& d, DesignKind kind, const DesignOverrides& o,
                  const std::vector<Prepared>& prepared) {
  std::ostringstream target;
  target << d.kappa_inf_target;
  if (o.r_n) {
    d.r_n_source = "set on the command line";
  } else if (kind == DesignKind::paper) {
    d.r_n_source = "the paper's value (Section V-C)";
  } else {
    d.r_n_source =
        "measured: trial-to-trial variance of repeated trials with u = 0 "
        "(ilc::estimate_noise_variance)";
  }
  if (o.r_delta_d) {
    d.r_delta_d_source = "set on the command line";
  } else if (kind == DesignKind::paper) {
    d.r_delta_d_source = "the paper's value (Section V-C)";
  } else {
    d.r_delta_d_source =
        "r_n kappa_inf^2 / (1 - kappa_inf), the fixed point of the p recursion for kappa_inf = " +
        target.str() + " (ilc::r_delta_d_for_kappa)";
  }
  for (const Prepared& p : prepared) {
    for (int i = 0; i < kAxes; ++i) {
      const NoiseEstimate& noise = p.noise[static_cast<std::size_t>(i)];
      AxisDesign a;
      a.experiment = p.spec.name;
      a.motor = i + 1;
      if (kind == DesignKind::procedure) {
        a.r_n = o.r_n.value_or(noise.r_n);
        if (!o.r_n) {
          a.noise_degrees = noise.degrees;
          a.noise_relative_std = noise.relative_std;
        }
        a.r_delta_d = o.r_delta_d.value_or(r_delta_d_for_kappa(a.r_n, d.kappa_inf_target));
      } else {
        a.r_n = o.r_n.value_or(paper::r_n);
        a.r_delta_d = o.r_delta_d.value_or(paper::r_delta_d);
      }
      d.axes.push_back(a);
    }
  }
}

KalmanOptions kalman_for(Algorithm a, const DesignValues& d, const AxisDesign& ax) {
  KalmanOptions k;
  k.p0 = d.p0;
  k.r_n = ax.r_n;
  k.r_delta_d = ax.r_delta_d;
  k.kappa = d.kappa;
  switch (a) {
    case Algorithm::adaptive:
    case Algorithm::adaptive_alone:
      k.rule = GainRule::adaptive;
      break;
    case Algorithm::fixed_gain:
    case Algorithm::fixed_gain_alone:
      k.rule = GainRule::fixed;
      break;
    case Algorithm::adaptive_large_r_delta_d:
      k.rule = GainRule::adaptive;
      k.r_delta_d = d.large_r_delta_d_factor * ax.r_delta_d;
      break;
    case Algorithm::traditional:
    case Algorithm::adaptive_mimo:  // make_group_algorithm
    case Algorithm::fixed_gain_mimo:
      break;
  }
  return k;
}

// Everything that determines the inputs and the reported numbers of one run: two runs with the
// same signature give the same records, so designs that share them share the simulation.
std::string run_signature(Algorithm a, int alone, const Prepared& p, const DesignValues& d) {
  std::ostringstream s;
  s << std::setprecision(17) << p.spec.name << '|' << algorithm_name(a) << '|' << alone << '|';
  if (a == Algorithm::traditional) {
    s << d.filter_order << ' ' << d.q_cutoff << ' ' << d.l_gain << ' ' << d.l_shift;
    return s.str();
  }
  s << d.zeta << ' ' << d.filter_order << ' ' << d.cutoff << ' ' << d.delta_g << ' ' << d.p0;
  if (a == Algorithm::fixed_gain || a == Algorithm::fixed_gain_alone ||
      a == Algorithm::fixed_gain_mimo) {
    s << ' ' << d.kappa;  // the fixed rule uses neither r_n nor r_Delta_d (p stays p0)
    return s.str();
  }
  if (a == Algorithm::adaptive_mimo) {
    for (int m = 1; m <= kAxes; ++m) s << ' ' << d.axis(p.spec.name, m).r_n;
    s << ' ' << d.group_r_delta_d(p.spec.name);
    return s.str();
  }
  for (int m = 1; m <= kAxes; ++m) {
    const KalmanOptions k = kalman_for(a, d, d.axis(p.spec.name, m));
    s << ' ' << k.r_n << ' ' << k.r_delta_d;
  }
  return s.str();
}

std::unique_ptr<LearningAlgorithm> make_algorithm(Algorithm a, const Prepared& p,
                                                  const DesignValues& d, int motor) {
  const Eigen::Index n = p.reference.samples();
  if (a == Algorithm::traditional) {
    return std::make_unique<TraditionalIlc>(
        zero_phase_filter(butterworth(d.filter_order, d.q_cutoff), n),
        shifted_filter(d.l_gain, d.l_shift, n));
  }
  LqWeights w;
  w.zeta = d.zeta;
  w.H = butterworth(d.filter_order, d.cutoff);
  w.delta_g = d.delta_g;
  LqOperatorPtr lq =
      make_lq(p.design_model[static_cast<std::size_t>(motor)], w, n, Backend::automatic);
  return std::make_unique<KalmanIlc>(std::move(lq),
                                     kalman_for(a, d, d.axis(p.spec.name, motor + 1)));
}

struct RunOutput {
  std::vector<IterationRecord> iterations;
  std::vector<PathRecord> paths;
};

// The three motors as one group: MimoKalmanIlc with one gain per motor on the 3 x 3 model's
// structured LQ design, the design's zeta, H, Delta_G, p0, fixed kappa and each motor's r_n; one
// r_Delta_d for the group (DesignValues::group_r_delta_d).
std::unique_ptr<MimoKalmanIlc> make_group_algorithm(Algorithm a, const Prepared& p,
                                                    const DesignValues& d, bool decoupled) {
  MimoLqWeights w;
  w.zeta = d.zeta;
  w.H = {butterworth(d.filter_order, d.cutoff)};
  w.delta_g = d.delta_g;
  const TransferMatrix G =
      decoupled ? TransferMatrix::diagonal({p.design_model.begin(), p.design_model.end()})
                : p.group->fit.model;
  MimoLqOperatorPtr lq = make_mimo_lq(G, w, p.reference.samples(), Backend::structured);
  MimoKalmanOptions k;
  k.rule = a == Algorithm::adaptive_mimo ? GainRule::adaptive : GainRule::fixed;
  k.gain = GainStructure::per_output;
  k.p0 = d.p0;
  k.r_n.clear();
  for (int m = 1; m <= kAxes; ++m) k.r_n.push_back(d.axis(p.spec.name, m).r_n);
  k.r_delta_d = d.group_r_delta_d(p.spec.name);
  k.kappa = d.kappa;
  return std::make_unique<MimoKalmanIlc>(std::move(lq), std::move(k));
}

// One run of K trials; `alone` in 0..2 lets only that motor learn (its records only).
RunOutput run_one(const RobotModel& robot, const Prepared& p, int index, Algorithm a, int alone,
                  const DesignValues& d, const ExperimentOptions& options, const ServoDesign& servo,
                  const EncoderSpec& encoder, Progress& progress) {
  ArmSimulator sim(robot, servo, encoder);
  sim.set_initial_pose(p.q0);
  const bool group = is_mimo(a);
  const Eigen::Index n = p.reference.samples();
  std::array<std::unique_ptr<LearningAlgorithm>, kAxes> algs;
  std::array<LearningState, kAxes> states;
  std::array<StepWorkspace, kAxes> work;  // reused by every step of the run
  std::unique_ptr<MimoKalmanIlc> group_alg;
  LearningState group_state;
  StepWorkspace group_work;
  Vector stacked_y(kAxes * n);
  if (group) {
    group_alg = make_group_algorithm(a, p, d, options.mimo_decoupled_model);
    group_state = group_alg->initial_state();
  } else {
    for (int i = 0; i < kAxes; ++i) {
      const auto ii = static_cast<std::size_t>(i);
      algs[ii] = make_algorithm(a, p, d, i);
      states[ii] = algs[ii]->initial_state();
    }
  }
  const std::string name = algorithm_name(a);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  RunOutput out;
  for (int k = 0; k < options.iterations; ++k) {
    std::array<Vector, kAxes> u;
    for (int i = 0; i < kAxes; ++i) {
      if (group) {
        u[static_cast<std::size_t>(i)] = group_state.u.segment(i * n, n);
      } else if (alone < 0 || alone == i) {
        u[static_cast<std::size_t>(i)] = states[static_cast<std::size_t>(i)].u;
      }
    }
    const TrialOutput trial = sim.run(p.reference, u, seed_for(options.seed, index, k));
    TrialReport group_rep;
    if (group) {
      for (int i = 0; i < kAxes; ++i)
        stacked_y.segment(i * n, n) = trial.measured[static_cast<std::size_t>(i)];
      group_rep = group_alg->step(group_state, stacked_y, nullptr, group_work);
    }
    for (int i = 0; i < kAxes; ++i) {
      if (alone >= 0 && alone != i) continue;
      const auto ii = static_cast<std::size_t>(i);
      TrialReport rep;
      if (group) {
        rep.kappa = group_rep.kappa_outputs[i];
        if (group_rep.p_outputs.size()) rep.p = group_rep.p_outputs[i];
        if (group_rep.r_delta_outputs.size()) rep.r_delta = group_rep.r_delta_outputs[i];
        rep.norm_inf = norm_inf(trial.measured[ii]);
        rep.norm_2 = trial.measured[ii].norm();
      } else {
        rep = algs[ii]->step(states[ii], trial.measured[ii], nullptr, work[ii]);
      }
      IterationRecord r;
      r.design = d.name;
      r.experiment = p.spec.name;
      r.algorithm = name;
      r.motor = i + 1;
      r.iteration = k;
      r.kappa = rep.kappa.value_or(nan);
      r.p = rep.p.value_or(nan);
      r.r_delta = rep.r_delta.value_or(nan);
      r.motor_inf = rep.norm_inf;
      r.motor_2 = rep.norm_2;
      r.motor_true_inf = norm_inf(trial.motor_true[ii]);
      r.motor_true_2 = trial.motor_true[ii].norm();
      r.arm_inf = norm_inf(trial.arm[ii]);
      r.arm_2 = trial.arm[ii].norm();
      out.iterations.push_back(r);
    }
    progress.tick(d.name + " " + p.spec.name + " " + name +
                  (alone >= 0 ? " motor " + std::to_string(alone + 1) : "") + " iteration " +
                  std::to_string(k));
    if (alone >= 0) continue;  // the path of a one-motor run says nothing about the algorithm
    PathRecord pr;
    pr.design = d.name;
    pr.experiment = p.spec.name;
    pr.algorithm = name;
    pr.iteration = k;
    pr.max_mm = 1e3 * norm_inf(trial.path_error);
    pr.rms_mm = 1e3 * std::sqrt(trial.path_error.squaredNorm() /
                                static_cast<double>(trial.path_error.size()));
    pr.saturated_ticks = trial.saturated_ticks;
    out.paths.push_back(pr);
  }
  return out;
}

// One simulated run and the designs whose records it stands for.
struct Job {
  int experiment = 0;
  Algorithm algorithm = Algorithm::adaptive;
  int alone = -1;
  std::vector<std::size_t> designs;  ///< indices into ComparisonResult::designs
};

// `ilc check` of every design, experiment, motor and algorithm on the true-loop fit.
std::vector<CheckRecord> run_checks(const ComparisonResult& result,
                                    const std::vector<Prepared>& prepared) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double to_hz = 1.0 / (2.0 * std::numbers::pi * result.servo.sample_time);
  std::vector<CheckRecord> out;
  for (const DesignValues& d : result.designs) {
    for (const Prepared& p : prepared) {
      for (const char* algorithm : {"adaptive", "fixed_gain", "traditional"}) {
        for (int i = 0; i < kAxes; ++i) {
          const auto ii = static_cast<std::size_t>(i);
          const TrueLoop& loop = p.true_loops[ii];
          CheckRecord c;
          c.design = d.name;
          c.experiment = p.spec.name;
          c.algorithm = algorithm;
          c.motor = i + 1;
          c.samples = p.reference.samples();
          const TrialMap map =
              check_map(algorithm, d, d.axis(p.spec.name, i + 1), p.design_model[ii]);
          c.report = analyse_trial_map(map, loop.fit, c.samples, MapMethod::frequency);
          c.kappa_min = c.kappa_max = nan;
          double lo = 1.0, hi = 1.0;
          if (const auto* k = std::get_if<KalmanMap>(&map)) {
            c.kappa_min = lo = k->kappa_min;
            c.kappa_max = hi = k->kappa_max;
          }
          c.hz_norm = c.report.omega_norm * to_hz;
          double w = 0.0;
          c.spectral_norm = spectral_map_norm(map, loop.spectral, lo, hi, &w);
          c.spectral_hz = w * to_hz;
          out.push_back(c);
        }
      }
    }
  }
  return out;
}

}  // namespace

TrialMap check_map(const std::string& algorithm, const DesignValues& design, const AxisDesign& axis,
                   const TransferFunction& model) {
  if (algorithm == "traditional") {
    TraditionalMap t;
    t.Hq = butterworth(design.filter_order, design.q_cutoff);
    t.l_gain = design.l_gain;
    t.l_shift = design.l_shift;
    return t;
  }
  KalmanMap k{model, design.zeta, butterworth(design.filter_order, design.cutoff), 1.0, 1.0};
  if (algorithm == "fixed_gain") {
    k.kappa_min = k.kappa_max = design.kappa;
  } else if (algorithm == "adaptive") {
    k.kappa_min = kappa_infinity(axis.r_n, axis.r_delta_d);
  } else {
    throw InvalidArgument("check: algorithm '" + algorithm +
                          "' unknown, expected adaptive, fixed_gain or traditional");
  }
  return k;
}

int choose_group_order(const std::vector<GroupOrderCandidate>& candidates, double tolerance) {
  double best = -std::numeric_limits<double>::infinity();
  std::string reasons;
  for (const GroupOrderCandidate& c : candidates) {
    if (c.usable) {
      best = std::max(best, c.mean_validation_fit);
    } else {
      if (!reasons.empty()) reasons += "; ";
      reasons += "order " + std::to_string(c.order) + " " + c.reason;
    }
  }
  if (!std::isfinite(best)) {
    throw InvalidArgument("3 x 3 model: no usable ARX order among " +
                          std::to_string(candidates.size()) +
                          " candidates, expected at least one stable fit (" + reasons + ")");
  }
  int chosen = std::numeric_limits<int>::max();
  for (const GroupOrderCandidate& c : candidates) {
    if (c.usable && c.mean_validation_fit >= best - tolerance) chosen = std::min(chosen, c.order);
  }
  return chosen;
}

Matrix one_step_prediction(const TransferMatrix& G, const Matrix& u, const Matrix& y) {
  const Eigen::Index n = u.rows();
  if (y.rows() != n || u.cols() != G.inputs() || y.cols() != G.outputs()) {
    throw InvalidArgument("one-step prediction: u is " + std::to_string(u.rows()) + " x " +
                          std::to_string(u.cols()) + " and y " + std::to_string(y.rows()) + " x " +
                          std::to_string(y.cols()) + ", expected n x " +
                          std::to_string(G.inputs()) + " and n x " + std::to_string(G.outputs()));
  }
  Matrix y_hat = y;
  for (int i = 0; i < G.outputs(); ++i) {
    const std::vector<double>* den = nullptr;
    std::vector<int> inputs;
    for (int j = 0; j < G.inputs(); ++j) {
      const TransferFunction& g = G(i, j);
      if (std::all_of(g.num().begin(), g.num().end(), [](double c) { return c == 0.0; })) continue;
      if (g.num()[0] != 0.0) {
        throw InvalidArgument("one-step prediction: G(" + std::to_string(i) + ", " +
                              std::to_string(j) + ") has a direct feedthrough " +
                              format_value(g.num()[0]) + ", expected 0");
      }
      if (g.den()[0] != 1.0 || (den && *den != g.den())) {
        throw InvalidArgument("one-step prediction: row " + std::to_string(i) +
                              " has different or non-monic denominators, expected one monic A_i "
                              "per output (ARX)");
      }
      den = &g.den();
      inputs.push_back(j);
    }
    if (!den) continue;  // no input reaches this output: y_hat = y
    std::size_t order = den->size() - 1;
    for (int j : inputs) order = std::max(order, G(i, j).num().size() - 1);
    for (Eigen::Index t = static_cast<Eigen::Index>(order); t < n; ++t) {
      double v = 0.0;
      for (std::size_t l = 1; l < den->size(); ++l)
        v -= (*den)[l] * y(t - static_cast<Eigen::Index>(l), i);
      for (int j : inputs) {
        const std::vector<double>& b = G(i, j).num();
        for (std::size_t l = 1; l < b.size(); ++l)
          v += b[l] * u(t - static_cast<Eigen::Index>(l), j);
      }
      y_hat(t, i) = v;
    }
  }
  return y_hat;
}

ComparisonResult run_comparison(const ExperimentOptions& options) {
  options.validate();
  const auto start = std::chrono::steady_clock::now();
  const RobotModel robot = options.robot_model.empty() ? RobotModel::load_default()
                                                       : RobotModel::load_file(options.robot_model);
  ComparisonResult result;
  result.robot_source = robot.source();
  result.options = options;
  // The runs are independent: one thread per core, at most one per run.
  result.threads = static_cast<int>(default_threads());
  const ServoDesign servo;
  EncoderSpec encoder;
  if (options.encoder_noise) encoder.noise_std = *options.encoder_noise;
  encoder.validate();
  result.servo = servo;
  result.encoder = encoder;
  for (int i = 0; i < kAxes; ++i) {
    result.gains[static_cast<std::size_t>(i)] = design_gains(robot.axis(i).rotor_inertia, servo);
    result.gear_ratio[static_cast<std::size_t>(i)] = robot.axis(i).gear_ratio;
  }
  result.identification = options.identification;
  const IdentificationSettings id = result.identification;

  const std::vector<ExperimentCase> cases = paper_experiments();
  const int ncases = static_cast<int>(cases.size());
  const bool measure_noise =
      !options.overrides.r_n && std::find(options.designs.begin(), options.designs.end(),
                                          DesignKind::procedure) != options.designs.end();
  const int noise_trials = measure_noise ? options.noise_trials : 0;
  Progress progress;
  progress.sink = options.progress;
  progress.total = ncases * (kAxes + 2 + noise_trials + 1 + kAxes * options.true_loop.trials);

  std::vector<Prepared> prepared(cases.size());
  parallel_for(
      cases.size(),
      [&](std::size_t c) {
        prepared[c] = prepare(robot, cases[c], static_cast<int>(c), options, id, servo, encoder,
                              noise_trials, progress);
      },
      static_cast<unsigned>(result.threads));

  std::vector<DesignKind> kinds;  // each design once, in the order given
  for (DesignKind k : options.designs) {
    if (std::find(kinds.begin(), kinds.end(), k) == kinds.end()) kinds.push_back(k);
  }
  for (DesignKind k : kinds) {
    DesignValues d = base_design(k, options.overrides);
    axis_designs(d, k, options.overrides, prepared);
    result.designs.push_back(std::move(d));
  }

  // The jobs: per experiment (the longer trial first, for a better balance), algorithm and
  // design; designs with the same signature share one run.
  std::vector<Job> jobs;
  std::vector<std::string> signatures;
  for (int c = 0; c < ncases; ++c) {
    for (Algorithm a : options.algorithms) {
      const bool one_motor = a == Algorithm::fixed_gain_alone || a == Algorithm::adaptive_alone;
      const int variants = one_motor ? kAxes : 1;
      for (int v = 0; v < variants; ++v) {
        const int alone = one_motor ? v : -1;
        for (std::size_t d = 0; d < result.designs.size(); ++d) {
          const std::string sig =
              run_signature(a, alone, prepared[static_cast<std::size_t>(c)], result.designs[d]);
          const auto it = std::find(signatures.begin(), signatures.end(), sig);
          if (it != signatures.end()) {
            jobs[static_cast<std::size_t>(it - signatures.begin())].designs.push_back(d);
            continue;
          }
          signatures.push_back(sig);
          jobs.push_back({c, a, alone, {d}});
        }
      }
    }
  }
  progress.total += static_cast<int>(jobs.size()) * options.iterations;

  std::vector<RunOutput> outputs(jobs.size());
  parallel_for(
      jobs.size(),
      [&](std::size_t j) {
        const Job& job = jobs[j];
        outputs[j] =
            run_one(robot, prepared[static_cast<std::size_t>(job.experiment)], job.experiment,
                    job.algorithm, job.alone, result.designs[job.designs.front()], options, servo,
                    encoder, progress);
      },
      static_cast<unsigned>(result.threads));

  for (const Prepared& p : prepared) {
    result.cases.push_back(p.info);
    result.models.insert(result.models.end(), p.models.begin(), p.models.end());
    result.groups.push_back(*p.group);
    result.true_loops.insert(result.true_loops.end(), p.true_loops.begin(), p.true_loops.end());
  }
  result.checks = run_checks(result, prepared);
  // The backend make_lq chooses depends on n and the model order only: the same for every run.
  {
    LqWeights w = paper::lq_weights();
    result.backend = make_lq(prepared.front().design_model[0], w,
                             prepared.front().reference.samples(), Backend::automatic)
                                 ->backend() == Backend::structured
                         ? "structured"
                         : "dense";
  }
  // Records in design order, then job order.
  for (std::size_t d = 0; d < result.designs.size(); ++d) {
    for (std::size_t j = 0; j < jobs.size(); ++j) {
      if (std::find(jobs[j].designs.begin(), jobs[j].designs.end(), d) == jobs[j].designs.end())
        continue;
      for (IterationRecord x : outputs[j].iterations) {
        x.design = result.designs[d].name;
        result.iterations.push_back(std::move(x));
      }
      for (PathRecord x : outputs[j].paths) {
        x.design = result.designs[d].name;
        result.paths.push_back(std::move(x));
      }
    }
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace ilc::robot
