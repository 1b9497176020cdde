// ilc-experiment: the paper's robot experiment (Section V) on the simulated arm, with the
// paper's design and the paper's design procedure applied in this plant's units. The one entry
// point of the experiment; `ilc experiment ARGS` runs `ilc-experiment ARGS`.
//
// Exit status: 0 success, 2 bad input (an option, a value, the robot file's name), 1 any other
// failure (a robot file MuJoCo rejects, an unwritable output directory, ...).
#include <CLI/CLI.hpp>
#include <ilc/types.hpp>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "ilc/robot/experiment.hpp"
#include "ilc/robot/report.hpp"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

// A value option whose absence leaves the design's own value.
template <class T>
CLI::Option* add_value(CLI::App& app, const std::string& name, std::optional<T>& target,
                       const std::string& help, const std::string& type) {
  return app
      .add_option_function<T>(
          name, [&target](const T& v) { target = v; }, help)
      ->type_name(type);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "ilc-experiment: the adaptive ILC experiment of Norrlof (2002), Section V, on a simulated\n"
      "IRB1400-class arm (MuJoCo): identification, then the adaptive, fixed-gain and traditional "
      "ILCs\n"
      "for the paper's design and for the paper's design procedure in this plant's units."};
  app.footer(
      "Exit status: 0 success, 2 bad input (an option or its value), 1 any other failure.\n"
      "See docs/robot-experiment.md.");
  ilc::robot::ExperimentOptions o;
  std::string out_dir = o.out_dir.string();
  std::string robot;
  std::vector<std::string> designs;
  std::vector<std::string> algorithms;
  bool no_plots = false;
  bool quiet = false;
  app.add_option("--out", out_dir, "Output directory")->capture_default_str()->type_name("DIR");
  app.add_option("--robot", robot,
                 "Robot model (MJCF XML); default: the embedded IRB1400-class model")
      ->type_name("MODEL.xml");
  app.add_option("--iterations", o.iterations, "Trials per run (1..1000)")
      ->capture_default_str()
      ->type_name("K");
  app.add_option("--seed", o.seed, "Random seed of the encoder noise and the identification")
      ->capture_default_str()
      ->type_name("S");
  app.add_flag("--paper-models", o.paper_models,
               "Design with the paper's models (19) instead of the identified ones");
  app.add_option("--design", designs, "Designs to run: paper, procedure (default: both)")
      ->delimiter(',')
      ->check(CLI::IsMember({"paper", "procedure"}))
      ->type_name("paper|procedure");
  app.add_option(
         "--algorithms", algorithms,
         "Algorithms to run, comma-separated (default: all): adaptive, fixed_gain, traditional, "
         "adaptive_large_rdd, fixed_gain_alone, adaptive_alone, adaptive_mimo, fixed_gain_mimo "
         "(the last two: "
         "the three motors learned jointly on the identified 3 x 3 model, beyond the paper)")
      ->delimiter(',')
      ->check(
          CLI::IsMember({"adaptive", "fixed_gain", "traditional", "adaptive_large_rdd",
                         "fixed_gain_alone", "adaptive_alone", "adaptive_mimo", "fixed_gain_mimo"}))
      ->type_name("LIST");
  ilc::robot::DesignOverrides& d = o.overrides;
  add_value(app, "--r-n", d.r_n, "r_n for every design (default: paper 5e-5; procedure measured)",
            "X");
  add_value(app, "--r-delta-d", d.r_delta_d,
            "r_Delta_d for every design (default: paper 1e-6; procedure from kappa_inf)", "X");
  add_value(app, "--kappa-inf", d.kappa_inf,
            "procedure: the kappa_inf r_Delta_d is chosen for (default 0.1)", "X");
  add_value(app, "--zeta", d.zeta, "W_z = zeta I (default 1e3)", "X");
  add_value(app, "--cutoff", d.cutoff,
            "cutoff of H, W_u^-1 = H H^T, as a fraction of Nyquist (default 0.2)", "X");
  add_value(app, "--delta-g", d.delta_g, "Delta_G = delta_g I (default 0.5)", "X");
  add_value(app, "--p0", d.p0, "p_0 (default 1e4)", "X");
  add_value(app, "--kappa", d.kappa, "the fixed gain of the fixed-gain design (default 0.99)", "X");
  add_value(app, "--l-gain", d.l_gain, "traditional ILC (14): L = l_gain q^l_shift (default 0.9)",
            "X");
  add_value(app, "--l-shift", d.l_shift, "traditional ILC (14): the shift of L (default 4)", "N");
  add_value(app, "--q-cutoff", d.q_cutoff,
            "traditional ILC (14): cutoff of Q = H H^T (default 0.2)", "X");
  add_value(app, "--encoder-noise", o.encoder_noise,
            "encoder noise std before quantisation (rad motor; default 5e-5)", "X");
  app.add_option("--noise-trials", o.noise_trials,
                 "procedure: repeated trials with u = 0 for r_n (2..100)")
      ->capture_default_str()
      ->type_name("M");
  app.add_flag("--no-plots", no_plots, "Do not draw the PNG figures (everything else is written)");
  app.add_flag("--quiet", quiet, "No progress line on stderr");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "ilc-experiment: error: " << e.what() << " (see ilc-experiment --help)\n";
    return kExitBadInput;
  }

  o.out_dir = out_dir;
  o.robot_model = robot;
  o.plots = !no_plots;
  if (!designs.empty()) {
    o.designs.clear();
    for (const auto& s : designs) {
      o.designs.push_back(s == "paper" ? ilc::robot::DesignKind::paper
                                       : ilc::robot::DesignKind::procedure);
    }
  }
  std::size_t last_len = 0;
  std::mutex progress_mutex;  // the experiment reports from more than one thread
  if (!quiet) {
    o.progress = [&](const std::string& msg) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      // One updating line: return to its start, overwrite, blank what is left of the last one.
      std::cerr << '\r' << msg;
      if (msg.size() < last_len)
        std::cerr << std::string(last_len - msg.size(), ' ') << '\r' << msg;
      last_len = msg.size();
      std::cerr.flush();
    };
  }
  auto end_line = [&] {
    if (last_len) std::cerr << '\n';
    last_len = 0;
  };
  try {
    if (!algorithms.empty()) {
      o.algorithms.clear();
      for (const auto& a : algorithms) o.algorithms.push_back(ilc::robot::algorithm_from_name(a));
    }
    if (!robot.empty() && !std::filesystem::is_regular_file(robot)) {
      throw ilc::InvalidArgument("--robot " + robot +
                                 ": no such file, expected an MJCF robot model");
    }
    o.validate();
    ilc::robot::run_experiment(o);
  } catch (const ilc::InvalidArgument& e) {
    end_line();
    std::cerr << "ilc-experiment: error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    end_line();
    std::cerr << "ilc-experiment: error: " << e.what() << "\n";
    return kExitFailure;
  }
  end_line();
  std::cout << "experiment written to " << o.out_dir.string() << "\n";
  return kExitOk;
}
