#include "ilc/state_io.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <map>

namespace ilc {

bool operator==(const NamedField& a, const NamedField& b) {
  return a.name == b.name && a.kind == b.kind && a.rows == b.rows && a.cols == b.cols &&
         a.values.size() == b.values.size() &&
         (a.values.empty() ||
          std::memcmp(a.values.data(), b.values.data(), a.values.size() * sizeof(double)) == 0);
}

namespace {

using Kind = NamedField::Kind;

NamedField scalar(std::string name, double v) { return {std::move(name), Kind::scalar, 1, 1, {v}}; }

NamedField vector(std::string name, const Vector& v) {
  return {std::move(name), Kind::vector, v.size(), 1,
          std::vector<double>(v.data(), v.data() + v.size())};
}

NamedField matrix(std::string name, const Matrix& m) {
  return {std::move(name), Kind::matrix, m.rows(), m.cols(),
          std::vector<double>(m.data(), m.data() + m.size())};
}

const char* kind_name(Kind k) {
  switch (k) {
    case Kind::scalar:
      return "a scalar";
    case Kind::vector:
      return "a vector";
    case Kind::matrix:
      return "a matrix";
  }
  return "a field";
}

/// The fields by name, each to be taken exactly once.
class Fields {
 public:
  Fields(const std::vector<NamedField>& fields, const char* what) : what_(what) {
    for (const auto& f : fields) {
      if (!by_name_.emplace(f.name, &f).second)
        throw InvalidArgument(what_ + " field " + f.name + " appears twice, expected once");
      const auto count = static_cast<std::size_t>(f.rows) * static_cast<std::size_t>(f.cols);
      if (f.rows < 0 || f.cols < 0 || f.values.size() != count)
        throw InvalidArgument(what_ + " field " + f.name + " is " + std::to_string(f.rows) + "x" +
                              std::to_string(f.cols) + " with " + std::to_string(f.values.size()) +
                              " values, expected rows * cols values");
    }
  }

  const NamedField& take(const std::string& name, Kind kind) {
    const auto it = by_name_.find(name);
    if (it == by_name_.end())
      throw InvalidArgument(what_ + " field " + name + " is missing, expected " + kind_name(kind));
    const NamedField& f = *it->second;
    by_name_.erase(it);
    const bool shape_ok = kind == Kind::scalar   ? f.rows == 1 && f.cols == 1
                          : kind == Kind::vector ? f.cols == 1
                                                 : true;
    if (f.kind != kind || !shape_ok)
      throw InvalidArgument(what_ + " field " + name + " is " + kind_name(f.kind) + " " +
                            std::to_string(f.rows) + "x" + std::to_string(f.cols) + ", expected " +
                            kind_name(kind));
    return f;
  }

  bool has(const std::string& name) const { return by_name_.count(name) != 0; }

  double real(const std::string& name) { return take(name, Kind::scalar).values[0]; }

  long long integer(const std::string& name, long long min, long long max) {
    const double v = real(name);
    if (!(std::trunc(v) == v && v >= static_cast<double>(min) && v <= static_cast<double>(max)))
      throw InvalidArgument(what_ + " field " + name,
                            " " + format_value(v) + " must be an integer in " +
                                std::to_string(min) + ".." + std::to_string(max));
    return static_cast<long long>(v);
  }

  Vector vec(const std::string& name) {
    const NamedField& f = take(name, Kind::vector);
    return Eigen::Map<const Vector>(f.values.data(), f.rows);
  }

  Matrix mat(const std::string& name) {
    const NamedField& f = take(name, Kind::matrix);
    return Eigen::Map<const Matrix>(f.values.data(), f.rows, f.cols);
  }

  void finish() const {
    if (!by_name_.empty())
      throw InvalidArgument(what_ + " field " + by_name_.begin()->first +
                            " is unknown, expected only the fields flatten() writes");
  }

 private:
  std::string what_;
  std::map<std::string, const NamedField*> by_name_;
};

constexpr long long kMaxExactInteger = 9007199254740992LL;  // 2^53

void append_learning(std::vector<NamedField>& out, const LearningState& s) {
  // Every member, by structured binding: adding a member to LearningState without a field here
  // is a compile error ("type has 6 non-static data members but 5 names were provided").
  const auto& [iteration, u, z_hat, p, P, nominal_u, nominal_z, p_outputs] = s;
  out.push_back(scalar("iteration", static_cast<double>(iteration)));
  out.push_back(vector("u", u));
  out.push_back(vector("z_hat", z_hat));
  out.push_back(scalar("p", p));
  out.push_back(matrix("P", P));
  out.push_back(vector("nominal_u", nominal_u));
  out.push_back(vector("nominal_z", nominal_z));
  out.push_back(vector("p_outputs", p_outputs));
}

LearningState take_learning(Fields& f) {
  LearningState s;
  s.iteration = static_cast<long>(f.integer("iteration", 0, kMaxExactInteger));
  s.u = f.vec("u");
  s.z_hat = f.vec("z_hat");
  s.p = f.real("p");
  s.P = f.mat("P");
  // Written since model_free; a state saved before has neither and waits for nothing.
  if (f.has("nominal_u") || f.has("nominal_z")) {
    s.nominal_u = f.vec("nominal_u");
    s.nominal_z = f.vec("nominal_z");
  }
  // Written since the per-output gain of a group (mimo_algorithms.hpp); empty before.
  if (f.has("p_outputs")) s.p_outputs = f.vec("p_outputs");
  return s;
}

}  // namespace

std::vector<NamedField> flatten(const LearningState& state) {
  std::vector<NamedField> out;
  append_learning(out, state);
  return out;
}

std::vector<NamedField> flatten(const AxisState& state) {
  // As above: a new AxisState or WatchdogState member without a field does not compile.
  const auto& [learning, output, watchdog] = state;
  const auto& [growth, last_norm_2] = watchdog;
  std::vector<NamedField> out;
  append_learning(out, learning);
  out.push_back(vector("output", output));
  out.push_back(scalar("watchdog.growth", static_cast<double>(growth)));
  out.push_back(last_norm_2 ? vector("watchdog.last_norm_2", Vector::Constant(1, *last_norm_2))
                            : vector("watchdog.last_norm_2", Vector()));
  return out;
}

LearningState restore_learning_state(const std::vector<NamedField>& fields) {
  Fields f(fields, "learning state");
  LearningState s = take_learning(f);
  f.finish();
  return s;
}

AxisState restore_axis_state(const std::vector<NamedField>& fields) {
  Fields f(fields, "axis state");
  AxisState s;
  s.learning = take_learning(f);
  s.output = f.vec("output");
  s.watchdog.growth =
      static_cast<int>(f.integer("watchdog.growth", 0, std::numeric_limits<int>::max()));
  const Vector last = f.vec("watchdog.last_norm_2");
  if (last.size() > 1)
    throw InvalidArgument("axis state field watchdog.last_norm_2 has " +
                          std::to_string(last.size()) + " entries, expected 0 or 1");
  if (last.size() == 1) s.watchdog.last_norm_2 = last[0];
  f.finish();
  return s;
}

}  // namespace ilc
