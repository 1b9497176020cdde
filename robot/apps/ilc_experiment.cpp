// ilc_experiment [--out DIR] [--robot MODEL.xml] [--iterations K] [--seed S] [--paper-models]
// The direct entry point of the robot experiment; `ilc experiment` takes the same flags.
#include "ilc/robot/experiment.hpp"

#include <ilc/types.hpp>

#include <cstdlib>
#include <iostream>
#include <string>

namespace {

int usage(const std::string& error) {
  if (!error.empty()) std::cerr << "ilc_experiment: " << error << "\n";
  std::cerr << "usage: ilc_experiment [--out DIR] [--robot MODEL.xml] [--iterations K] "
               "[--seed S] [--paper-models]\n";
  return error.empty() ? 0 : 2;
}

}  // namespace

int main(int argc, char** argv) {
  ilc::robot::ExperimentOptions options;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw ilc::InvalidArgument(arg + " needs a value");
        return argv[++i];
      };
      if (arg == "--out") options.out_dir = value();
      else if (arg == "--robot") options.robot_model = value();
      else if (arg == "--iterations") options.iterations = std::stoi(value());
      else if (arg == "--seed") options.seed = std::stoull(value());
      else if (arg == "--paper-models") options.paper_models = true;
      else if (arg == "--help" || arg == "-h") return usage("");
      else return usage("unknown argument " + arg);
    }
    options.progress = [](const std::string& line) { std::cerr << "\r" << line << "\033[K" << std::flush; };
    ilc::robot::run_experiment(options);
    std::cerr << "\n";
    return 0;
  } catch (const ilc::InvalidArgument& e) {
    return usage(e.what());
  } catch (const std::logic_error& e) {  // std::stoi and friends
    return usage(std::string("bad number: ") + e.what());
  } catch (const std::exception& e) {
    std::cerr << "\nilc_experiment: " << e.what() << "\n";
    return 1;
  }
}
