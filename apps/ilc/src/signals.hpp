// Signals read together with their names, from a file that names them itself (a CSV header,
// the fields of a structured .npy array, the variables of a MAT file): identification and noise
// estimation read such files without a job.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace ilc::app {

struct NamedSignals {
  std::vector<std::string> axes;         ///< in the file's order
  std::vector<Eigen::VectorXd> columns;  ///< one per axis, all of one length
};

}  // namespace ilc::app
