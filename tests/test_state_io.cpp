// flatten / restore: round trips bit for bit, and every member is a field.
#include <cmath>
#include <cstring>

#include "testing.hpp"

namespace ilc {
namespace {

using ilc::testing::error_message;

bool bit_equal(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool bit_equal(const Matrix& a, const Matrix& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         (a.size() == 0 || std::memcmp(a.data(), b.data(),
                                       static_cast<std::size_t>(a.size()) * sizeof(double)) == 0);
}

// A member added to LearningState or AxisState without a field in state_io.cpp stops it from
// compiling (its structured bindings name every member). These asserts make the same point
// here, where a reviewer reads the test: the sizes below are those of the members that
// flatten() saves; a new member changes them.
static_assert(sizeof(LearningState) ==
                  sizeof(long) + 5 * sizeof(Vector) + sizeof(double) + sizeof(Matrix),
              "LearningState changed: add the new member to flatten/restore (state_io.cpp)");
static_assert(sizeof(WatchdogState) ==
                  alignof(std::optional<double>) + sizeof(std::optional<double>),
              "WatchdogState changed: add the new member to flatten/restore (state_io.cpp)");
static_assert(sizeof(AxisState) == sizeof(LearningState) + sizeof(Vector) + sizeof(WatchdogState),
              "AxisState changed: add the new member to flatten/restore (state_io.cpp)");

/// A state with every member set to a value that a default or a zero would not reproduce:
/// negative zero, a subnormal, the largest double, NaN payloads are not valid states.
LearningState awkward_state() {
  LearningState s;
  s.iteration = 123456789012LL;
  s.u = Vector(4);
  s.u << -0.0, 4.9e-324, 1.7976931348623157e308, 0.1;
  s.z_hat = Vector(4);
  s.z_hat << 1.0 / 3.0, -2.5e-310, 1e-300, -7.0;
  s.p = 3.0000000000000004;
  s.P = Matrix(2, 3);
  s.P << 1, 2, 3, 4, 5, std::nextafter(6.0, 7.0);
  s.nominal_u = Vector(4);
  s.nominal_u << 2.0, -0.0, -1e308, 5e-324;
  s.nominal_z = Vector(4);
  s.nominal_z << -3.5, 0.7, std::nextafter(1.0, 0.0), 9.0;
  s.p_outputs = Vector(3);
  s.p_outputs << 1e4, 5e-5, std::nextafter(2.0, 3.0);
  return s;
}

// LearningState's operator== (src/algorithms.cpp) does not compare p_outputs yet (the member is
// new and that file is another helper's this round): the comparisons below add it.
bool same(const LearningState& a, const LearningState& b) {
  return a == b && bit_equal(a.p_outputs, b.p_outputs);
}
bool same(const AxisState& a, const AxisState& b) {
  return a == b && bit_equal(a.learning.p_outputs, b.learning.p_outputs);
}

TEST(StateIo, LearningStateRoundTripsBitForBit) {
  const LearningState s = awkward_state();
  const auto fields = flatten(s);
  ASSERT_EQ(fields.size(), 8u);
  EXPECT_EQ(fields[0].name, "iteration");
  EXPECT_EQ(fields[4].name, "P");
  EXPECT_EQ(fields[5].name, "nominal_u");
  EXPECT_EQ(fields[6].name, "nominal_z");
  EXPECT_EQ(fields[7].name, "p_outputs");
  EXPECT_EQ(fields[7].rows, 3);
  EXPECT_EQ(fields[4].rows, 2);
  EXPECT_EQ(fields[4].cols, 3);
  const LearningState back = restore_learning_state(fields);
  EXPECT_EQ(back, s);
  EXPECT_EQ(back.iteration, s.iteration);
  EXPECT_TRUE(bit_equal(back.u, s.u));  // -0 stays -0
  EXPECT_TRUE(std::signbit(back.u[0]));
  EXPECT_TRUE(bit_equal(back.z_hat, s.z_hat));
  EXPECT_TRUE(bit_equal(back.p, s.p));
  EXPECT_TRUE(bit_equal(back.P, s.P));
  EXPECT_TRUE(bit_equal(back.nominal_u, s.nominal_u));
  EXPECT_TRUE(std::signbit(back.nominal_u[1]));
  EXPECT_TRUE(bit_equal(back.nominal_z, s.nominal_z));
  EXPECT_TRUE(bit_equal(back.p_outputs, s.p_outputs));
  // Order does not matter.
  auto reversed = fields;
  std::reverse(reversed.begin(), reversed.end());
  EXPECT_TRUE(same(restore_learning_state(reversed), s));
  // Changing any one field changes the restored state: no field is ignored.
  for (std::size_t i = 0; i < fields.size(); ++i) {
    auto changed = fields;
    if (changed[i].values.empty()) continue;
    changed[i].values[0] += 1.0;
    EXPECT_FALSE(same(restore_learning_state(changed), s)) << fields[i].name;
  }
}

TEST(StateIo, AlgorithmStatesRoundTripAndContinueIdentically) {
  const Eigen::Index n = 20;
  std::mt19937_64 rng(4);
  const auto lq = make_lq(paper::motor_model(2), paper::lq_weights(), n, Backend::dense);
  const KalmanIlc kalman(lq, paper::kalman_options());
  const FullCovarianceIlc full(lq, Matrix::Identity(n, n), 0.1 * Matrix::Identity(n, n),
                               0.01 * Matrix::Identity(n, n));
  const TraditionalIlc traditional = paper::traditional_ilc(n);
  for (const LearningAlgorithm* alg : {static_cast<const LearningAlgorithm*>(&kalman),
                                       static_cast<const LearningAlgorithm*>(&full),
                                       static_cast<const LearningAlgorithm*>(&traditional)}) {
    LearningState s = alg->initial_state();
    for (int k = 0; k < 3; ++k) alg->step(s, ilc::testing::random_vector(rng, n));
    LearningState back = restore_learning_state(flatten(s));
    EXPECT_EQ(back, s) << alg->name();
    alg->validate(back);
    const Vector y = ilc::testing::random_vector(rng, n);
    alg->step(s, y);
    alg->step(back, y);
    EXPECT_TRUE(bit_equal(back.u, s.u)) << alg->name();
    EXPECT_EQ(back, s);
  }
}

TEST(StateIo, AxisStateRoundTripsBitForBit) {
  AxisState s;
  s.learning = awkward_state();
  s.output = Vector(3);
  s.output << -0.0, 2.0, 1e-320;
  s.watchdog = WatchdogState{7, 0.30000000000000004};
  const auto fields = flatten(s);
  ASSERT_EQ(fields.size(), 11u);
  const AxisState back = restore_axis_state(fields);
  EXPECT_EQ(back, s);
  EXPECT_TRUE(bit_equal(back.learning.p_outputs, s.learning.p_outputs));
  EXPECT_TRUE(bit_equal(back.output, s.output));
  EXPECT_TRUE(bit_equal(*back.watchdog.last_norm_2, *s.watchdog.last_norm_2));
  // Before the first trial the watchdog has no last norm.
  s.watchdog = WatchdogState{};
  EXPECT_EQ(restore_axis_state(flatten(s)), s);
  for (std::size_t i = 0; i < fields.size(); ++i) {
    auto changed = fields;
    if (changed[i].values.empty()) continue;
    changed[i].values.back() += 1.0;
    EXPECT_FALSE(same(restore_axis_state(changed), back)) << fields[i].name;
  }
}

TEST(StateIo, BadFieldsNameTheField) {
  auto fields = flatten(awkward_state());
  auto missing = fields;
  missing.erase(missing.begin() + 2);
  EXPECT_EQ(error_message([&] { restore_learning_state(missing); }),
            "learning state field z_hat is missing, expected a vector");
  auto extra = fields;
  extra.push_back({"q", NamedField::Kind::scalar, 1, 1, {1.0}});
  EXPECT_EQ(error_message([&] { restore_learning_state(extra); }),
            "learning state field q is unknown, expected only the fields flatten() writes");
  auto twice = fields;
  twice.push_back(fields[1]);
  EXPECT_EQ(error_message([&] { restore_learning_state(twice); }),
            "learning state field u appears twice, expected once");
  auto kind = fields;
  kind[3].kind = NamedField::Kind::vector;
  EXPECT_EQ(error_message([&] { restore_learning_state(kind); }),
            "learning state field p is a vector 1x1, expected a scalar");
  auto fraction = fields;
  fraction[0].values[0] = 2.5;
  EXPECT_EQ(error_message([&] { restore_learning_state(fraction); }),
            "learning state field iteration 2.5 must be an integer in 0..9007199254740992");
  auto size = fields;
  size[1].values.pop_back();
  EXPECT_EQ(error_message([&] { restore_learning_state(size); }),
            "learning state field u is 4x1 with 3 values, expected rows * cols values");
  // A state saved before model_free existed has neither nominal field and restores with both
  // empty; one of the two alone is damage.
  auto old = fields;
  old.resize(5);
  LearningState expected = awkward_state();
  expected.nominal_u.resize(0);
  expected.nominal_z.resize(0);
  expected.p_outputs.resize(0);
  EXPECT_TRUE(same(restore_learning_state(old), expected));
  // One saved before the per-output gain existed has no p_outputs and restores with it empty.
  auto before_mimo = fields;
  before_mimo.pop_back();
  ASSERT_EQ(before_mimo.size(), 7u);
  LearningState no_outputs = awkward_state();
  no_outputs.p_outputs.resize(0);
  EXPECT_TRUE(same(restore_learning_state(before_mimo), no_outputs));
  auto half = before_mimo;
  half.pop_back();
  EXPECT_EQ(error_message([&] { restore_learning_state(half); }),
            "learning state field nominal_z is missing, expected a vector");
  // A learning state is not an axis state.
  EXPECT_EQ(error_message([&] { restore_axis_state(fields); }),
            "axis state field output is missing, expected a vector");
}

}  // namespace
}  // namespace ilc
