#include "ilc/robot/experiment.hpp"

#include "ilc/robot/path.hpp"
#include "ilc/robot/simulator.hpp"

#include <ilc/algorithms.hpp>
#include <ilc/butterworth.hpp>
#include <ilc/lq.hpp>
#include <ilc/operators.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>
#include <sstream>
#include <thread>

namespace ilc::robot {

void ExperimentOptions::validate() const {
  require(iterations >= 1 && iterations <= 1000, "iterations", iterations, "in 1..1000");
  if (out_dir.empty()) throw InvalidArgument("output directory must not be empty");
}

std::vector<ExperimentCase> paper_experiments() {
  return {{"exp1", {1.300, 0.100, 0.660}, 0.100}, {"exp2", {0.600, 0.250, 0.800}, 0.250}};
}

std::string algorithm_name(Algorithm a) {
  switch (a) {
    case Algorithm::adaptive: return "adaptive";
    case Algorithm::fixed_gain: return "fixed_gain";
    case Algorithm::traditional: return "traditional";
    case Algorithm::adaptive_large_r_delta_d: return "adaptive_large_rdd";
    case Algorithm::fixed_gain_alone: return "fixed_gain_alone";
  }
  return "unknown";
}

namespace {

constexpr std::array<Algorithm, 4> kAlgorithms = {Algorithm::adaptive, Algorithm::fixed_gain,
                                                  Algorithm::traditional,
                                                  Algorithm::adaptive_large_r_delta_d};
constexpr int kIdentificationSamples = 1500;
constexpr double kIdentificationAmplitude = 0.2;  // rad (motor), about 1.7 mrad on the arm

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

// Everything one experiment needs, shared read-only by the runs once built.
struct Prepared {
  ExperimentCase spec;
  Vector3 q0;
  MotorReference reference;
  std::array<LqOperatorPtr, kAxes> lq;
  std::array<TransferFunction, kAxes> design_model{TransferFunction::gain(1.0),
                                                   TransferFunction::gain(1.0),
                                                   TransferFunction::gain(1.0)};
  CaseInfo info;
  std::vector<IdentifiedModel> models;
  std::string backend;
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

// One experiment: reference, initial state, identification trials and the LQ designs.
Prepared prepare(const RobotModel& robot, const ExperimentCase& spec, int index,
                 const ExperimentOptions& options, const ServoDesign& servo,
                 const EncoderSpec& encoder, Progress& progress) {
  Prepared p;
  p.spec = spec;
  DataPtr scratch = make_data(robot);
  const Vector3 p1(spec.p1[0], spec.p1[1], spec.p1[2]);
  // Start from the elbow-up configuration of the arm (lower arm tilted forward).
  p.q0 = inverse_kinematics(robot, scratch.get(), p1, Vector3(std::atan2(p1.y(), p1.x()), 0.3, 0.0));
  PathMotion motion;
  motion.p1 = p1;
  motion.speed = spec.speed;
  motion.sample_time = servo.sample_time;
  p.reference = motor_reference(robot, scratch.get(),
                                make_reference(robot, scratch.get(), PlanarPath::fig4(), motion, p.q0));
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
    info.resonance_hz[ii] = std::sqrt(a.stiffness * (1.0 / jl + 1.0 / jm)) / (2.0 * std::numbers::pi);
    info.antiresonance_hz[ii] = std::sqrt(a.stiffness / jl) / (2.0 * std::numbers::pi);
    info.max_motor_speed[ii] = p.reference.omega.row(i).cwiseAbs().maxCoeff();
    info.max_ff_torque[ii] = p.reference.torque.row(i).cwiseAbs().maxCoeff();
  }

  // Identification: one trial per motor, random steps on its position reference while the
  // other two hold, at the experiment's start pose.
  ArmSimulator sim(robot, servo, encoder);
  sim.set_initial_pose(p.q0);
  const MotorReference hold = motor_reference(
      robot, scratch.get(),
      hold_reference(robot, scratch.get(), p.q0, kIdentificationSamples, servo.sample_time));
  for (int i = 0; i < kAxes; ++i) {
    std::array<Vector, kAxes> u;
    u[static_cast<std::size_t>(i)] =
        random_steps(kIdentificationSamples, kIdentificationAmplitude, 5, 60, 25,
                     seed_for(options.seed, index, 2000 + i));
    const TrialOutput out = sim.run(hold, u, seed_for(options.seed, index, 1000 + i));
    IdentifiedModel m;
    m.experiment = spec.name;
    m.motor = i + 1;
    m.model = fit_first_order(u[static_cast<std::size_t>(i)], out.measured[static_cast<std::size_t>(i)]);
    m.paper = paper_model(i + 1);
    p.models.push_back(m);
    progress.tick(spec.name + " identification motor " + std::to_string(i + 1));
  }

  // The LQ designs of Section V-C, one per motor.
  LqWeights w;
  w.zeta = 1e3;
  w.H = butterworth(2, 0.2);
  w.delta_g = 0.5;
  for (int i = 0; i < kAxes; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    const FirstOrderModel& g = options.paper_models ? p.models[ii].paper : p.models[ii].model;
    p.design_model[ii] = g.transfer_function();
    p.lq[ii] = make_lq(p.design_model[ii], w, n, Backend::automatic);
  }
  p.backend = p.lq[0]->backend() == Backend::structured ? "structured" : "dense";
  return p;
}

std::unique_ptr<LearningAlgorithm> make_algorithm(Algorithm a, const Prepared& p, int motor) {
  const auto ii = static_cast<std::size_t>(motor);
  KalmanOptions k;  // p0 = 1e4, r_n = 5e-5, r_delta_d = 1e-6: Section V-C
  switch (a) {
    case Algorithm::adaptive:
      k.rule = GainRule::adaptive;
      return std::make_unique<KalmanIlc>(p.lq[ii], k);
    case Algorithm::fixed_gain:
    case Algorithm::fixed_gain_alone:
      k.rule = GainRule::fixed;
      k.kappa = 0.99;
      return std::make_unique<KalmanIlc>(p.lq[ii], k);
    case Algorithm::adaptive_large_r_delta_d:
      k.rule = GainRule::adaptive;
      k.r_delta_d = kLargeRDeltaD;
      return std::make_unique<KalmanIlc>(p.lq[ii], k);
    case Algorithm::traditional: {
      const Eigen::Index n = p.reference.samples();
      return std::make_unique<TraditionalIlc>(zero_phase_filter(butterworth(2, 0.2), n),
                                              shifted_filter(0.9, 4, n));
    }
  }
  throw std::logic_error("unknown algorithm");
}

struct RunOutput {
  std::vector<IterationRecord> iterations;
  std::vector<PathRecord> paths;
};

// One run of K trials; `alone` in 0..2 lets only that motor learn (its records only).
RunOutput run_one(const RobotModel& robot, const Prepared& p, int index, Algorithm a, int alone,
                  const ExperimentOptions& options, const ServoDesign& servo,
                  const EncoderSpec& encoder, Progress& progress) {
  ArmSimulator sim(robot, servo, encoder);
  sim.set_initial_pose(p.q0);
  std::array<std::unique_ptr<LearningAlgorithm>, kAxes> algs;
  std::array<LearningState, kAxes> states;
  for (int i = 0; i < kAxes; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    algs[ii] = make_algorithm(a, p, i);
    states[ii] = algs[ii]->initial_state();
  }
  const std::string name = algorithm_name(a);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  RunOutput out;
  for (int k = 0; k < options.iterations; ++k) {
    std::array<Vector, kAxes> u;
    for (int i = 0; i < kAxes; ++i) {
      if (alone < 0 || alone == i) u[static_cast<std::size_t>(i)] = states[static_cast<std::size_t>(i)].u;
    }
    const TrialOutput trial = sim.run(p.reference, u, seed_for(options.seed, index, k));
    for (int i = 0; i < kAxes; ++i) {
      if (alone >= 0 && alone != i) continue;
      const auto ii = static_cast<std::size_t>(i);
      const TrialReport rep = algs[ii]->step(states[ii], trial.measured[ii]);
      IterationRecord r;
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
    progress.tick(p.spec.name + " " + name + (alone >= 0 ? " motor " + std::to_string(alone + 1) : "") +
                  " iteration " + std::to_string(k));
    if (alone >= 0) continue;  // the path of a one-motor run says nothing about the algorithm
    PathRecord pr;
    pr.experiment = p.spec.name;
    pr.algorithm = name;
    pr.iteration = k;
    pr.max_mm = 1e3 * norm_inf(trial.path_error);
    pr.rms_mm = 1e3 * std::sqrt(trial.path_error.squaredNorm() / static_cast<double>(trial.path_error.size()));
    pr.saturated_ticks = trial.saturated_ticks;
    out.paths.push_back(pr);
  }
  return out;
}

// Runs jobs 0..count-1 on up to `threads` threads; rethrows the first exception.
template <class F>
void parallel_for(int count, int threads, F&& job) {
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&] {
    for (;;) {
      const int i = next.fetch_add(1);
      if (i >= count) return;
      try {
        job(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next = count;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min(threads, count); ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace

ComparisonResult run_comparison(const ExperimentOptions& options) {
  options.validate();
  const auto start = std::chrono::steady_clock::now();
  const RobotModel robot = options.robot_model.empty() ? RobotModel::load_default()
                                                       : RobotModel::load_file(options.robot_model);
  ComparisonResult result;
  result.robot_source = robot.source();
  result.options = options;
  // The 14 runs are independent: one thread per core, at most one per run.
  result.threads = static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 8u));
  const ServoDesign servo;
  const EncoderSpec encoder;
  result.servo = servo;
  result.encoder = encoder;
  for (int i = 0; i < kAxes; ++i) {
    result.gains[static_cast<std::size_t>(i)] = design_gains(robot.axis(i).rotor_inertia, servo);
  }

  const std::vector<ExperimentCase> cases = paper_experiments();
  const int ncases = static_cast<int>(cases.size());
  Progress progress;
  progress.sink = options.progress;
  // Jobs per experiment: the four algorithms, then fixed_gain_alone for each motor.
  const int per_case = static_cast<int>(kAlgorithms.size()) + kAxes;
  progress.total = ncases * kAxes + ncases * per_case * options.iterations;

  std::vector<Prepared> prepared(cases.size());
  parallel_for(ncases, result.threads, [&](int c) {
    prepared[static_cast<std::size_t>(c)] =
        prepare(robot, cases[static_cast<std::size_t>(c)], c, options, servo, encoder, progress);
  });

  const int njobs = ncases * per_case;
  std::vector<RunOutput> outputs(static_cast<std::size_t>(njobs));
  // Experiment 1 (the longer trial) first for a better balance on two threads.
  parallel_for(njobs, result.threads, [&](int j) {
    const int c = j / per_case;
    const int r = j % per_case;
    const int nalg = static_cast<int>(kAlgorithms.size());
    const Algorithm a = r < nalg ? kAlgorithms[static_cast<std::size_t>(r)] : Algorithm::fixed_gain_alone;
    const int alone = r < nalg ? -1 : r - nalg;
    outputs[static_cast<std::size_t>(j)] = run_one(robot, prepared[static_cast<std::size_t>(c)], c, a, alone,
                                                   options, servo, encoder, progress);
  });

  for (const Prepared& p : prepared) {
    result.cases.push_back(p.info);
    result.models.insert(result.models.end(), p.models.begin(), p.models.end());
    result.backend = p.backend;
  }
  for (RunOutput& o : outputs) {
    result.iterations.insert(result.iterations.end(), o.iterations.begin(), o.iterations.end());
    result.paths.insert(result.paths.end(), o.paths.begin(), o.paths.end());
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace ilc::robot
