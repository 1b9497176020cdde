// The learning state as named fields of doubles, and back: what a store writes and reads.
// Every member of LearningState and AxisState is a field, so that a store built on these cannot
// drop one silently (state_io.cpp stops compiling when a member is added without a field).
#pragma once

#include <string>
#include <vector>

#include "ilc/axis.hpp"

namespace ilc {

/// One saved member: a scalar (1 x 1), a vector (rows x 1) or a matrix, entries column-major.
struct NamedField {
  enum class Kind { scalar, vector, matrix };
  std::string name;
  Kind kind = Kind::scalar;
  Eigen::Index rows = 0;
  Eigen::Index cols = 0;
  std::vector<double> values;  ///< rows * cols entries

  friend bool operator==(const NamedField& a, const NamedField& b);
};

/// The fields of a LearningState, in this order:
///   "iteration" scalar k, "u" vector, "z_hat" vector, "p" scalar, "P" matrix (0 x 0 if unused),
///   "nominal_u" vector, "nominal_z" vector (0 entries unless model_free waits for its adjoint
///   trial), "p_outputs" vector (0 entries unless a group learns with a per-output gain,
///   mimo_algorithms.hpp).
/// Integers are exact as doubles up to 2^53.
std::vector<NamedField> flatten(const LearningState& state);
/// The LearningState fields followed by "output" vector, "watchdog.growth" scalar and
/// "watchdog.last_norm_2" vector of 0 entries (before the first trial) or 1 entry.
std::vector<NamedField> flatten(const AxisState& state);

/// Rebuilds a state from exactly the fields flatten() writes (in any order); values bit for bit.
/// A state without both "nominal_u" and "nominal_z" (saved before model_free existed) restores
/// with them empty; one without the other is refused as missing. A state without "p_outputs"
/// (saved before the per-output gain existed) restores with it empty.
/// @throws InvalidArgument naming the field when one is missing, unknown, repeated, of the
///         wrong kind or size, or an integer field is not an integer in range.
LearningState restore_learning_state(const std::vector<NamedField>& fields);
/// @throws InvalidArgument as restore_learning_state.
AxisState restore_axis_state(const std::vector<NamedField>& fields);

}  // namespace ilc
