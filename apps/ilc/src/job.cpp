#include "job.hpp"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <ilc/butterworth.hpp>
#include <ilc/families.hpp>
#include <ilc/lifted.hpp>
#include <ilc/model_free.hpp>
#include <ilc/operators.hpp>
#include <ilc/system.hpp>
#include <ilc/types.hpp>
#include <new>
#include <set>
#include <sstream>

#include "errors.hpp"
#include "numbers.hpp"

namespace ilc::app {
namespace {

// Keys and where they apply (docs/job-file.md).
const std::vector<std::string> top_keys = {"samples",       "sample_time", "time_column",
                                           "diverge_after", "axes",        "groups"};
const std::vector<std::string> common_axis_keys = {
    "name", "reference", "algorithm", "u_max", "du_max", "diverge_after", "diverge_policy"};
// What an axis learned in a group keeps (the learning keys are the group's).
const std::vector<std::string> grouped_axis_keys = {"name",   "reference",     "u_max",
                                                    "du_max", "diverge_after", "diverge_policy"};
const std::vector<std::string> kalman_keys = {"model",   "zeta",    "weight_filter",
                                              "p0",      "r_n",     "r_delta_d",
                                              "delta_g", "backend", "constraints"};
const std::vector<std::string> fixed_keys = {"kappa"};
const std::vector<std::string> traditional_keys = {"q_filter", "l_filter"};
// The families of docs/algorithms.md (issue 11).
const std::vector<std::string> norm_optimal_keys = {
    "model",         "error_weight", "input_weight", "change_weight",
    "weight_filter", "backend",      "constraints"};
const std::vector<std::string> gradient_keys = {"model", "step", "q_filter", "backend"};
const std::vector<std::string> inverse_keys = {"model", "gain", "q_filter", "backend"};
const std::vector<std::string> pd_keys = {"kp", "kd", "shift", "q_filter", "backend"};
// Model-free gradient ILC: the model is optional (`ilc check` uses it as the true plant).
const std::vector<std::string> model_free_keys = {"model", "alpha", "step"};

/// The algorithm-specific keys of each algorithm (besides common_axis_keys).
std::vector<std::string> keys_of(AlgorithmKind kind) {
  std::vector<std::string> out;
  auto add = [&](const std::vector<std::string>& v) { out.insert(out.end(), v.begin(), v.end()); };
  switch (kind) {
    case AlgorithmKind::fixed_gain:
      add(fixed_keys);
      [[fallthrough]];
    case AlgorithmKind::adaptive:
    case AlgorithmKind::kalman:
      add(kalman_keys);
      break;
    case AlgorithmKind::traditional:
      add(traditional_keys);
      break;
    case AlgorithmKind::norm_optimal:
      add(norm_optimal_keys);
      break;
    case AlgorithmKind::gradient:
      add(gradient_keys);
      break;
    case AlgorithmKind::inverse:
      add(inverse_keys);
      break;
    case AlgorithmKind::pd:
      add(pd_keys);
      break;
    case AlgorithmKind::model_free:
      add(model_free_keys);
      break;
  }
  return out;
}

const std::vector<AlgorithmKind> all_algorithms = {
    AlgorithmKind::adaptive,    AlgorithmKind::fixed_gain,   AlgorithmKind::kalman,
    AlgorithmKind::traditional, AlgorithmKind::norm_optimal, AlgorithmKind::gradient,
    AlgorithmKind::inverse,     AlgorithmKind::pd,           AlgorithmKind::model_free};
const std::vector<std::string> model_keys = {"num", "den"};
const std::vector<std::string> filter_keys = {"order", "cutoff"};
const std::vector<std::string> l_filter_keys = {"gain", "shift"};
const std::vector<std::string> constraint_keys = {"u_min", "u_max", "du_max", "max_iterations"};

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      std::size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string list(const std::vector<std::string>& keys) {
  std::string out;
  for (const auto& k : keys) out += (out.empty() ? "" : ", ") + k;
  return out;
}

int line_of(const YAML::Node& node) { return node.Mark().line + 1; }

class Reader {
 public:
  Reader(std::string source, std::vector<std::string>* warnings)
      : source_(std::move(source)), warnings_(warnings) {}

  [[noreturn]] void fail(int line, const std::string& key, const std::string& message) const {
    std::string where = source_ + ":" + std::to_string(line) + ": ";
    throw InputError(where + (key.empty() ? "" : key + ": ") + message);
  }
  [[noreturn]] void fail(const YAML::Node& node, const std::string& key,
                         const std::string& message) const {
    fail(line_of(node), key, message);
  }

  std::string shown(const YAML::Node& node) const {
    if (node.IsScalar()) {
      std::string quoted(1, '\'');  // built in place: GCC 12 warns falsely (-Wrestrict) on "'" + s
      quoted += escape_for_message(node.Scalar());
      quoted += '\'';
      return quoted;
    }
    if (node.IsSequence()) return "a list";
    if (node.IsMap()) return "a mapping";
    return "nothing";
  }

  /// Checks a mapping's keys: each known, each once, and applicable (allowed).
  void check_keys(const YAML::Node& map, const std::string& path,
                  const std::vector<std::string>& allowed, const std::vector<std::string>& known,
                  const std::string& why_not, const std::string& subject = "this axis") const {
    std::set<std::string> seen;
    for (auto it = map.begin(); it != map.end(); ++it) {
      const YAML::Node key = it->first;
      const std::string k = key.IsScalar() ? key.Scalar() : std::string();
      const std::string full = path.empty() ? k : path + "." + k;
      if (!key.IsScalar()) fail(key, path, "a key must be a plain name");
      if (!seen.insert(k).second) fail(key, full, "key given twice, expected each key once");
      if (std::find(allowed.begin(), allowed.end(), k) != allowed.end()) continue;
      if (std::find(known.begin(), known.end(), k) != known.end()) {
        // A key of another algorithm: kept so that one job can switch `algorithm:` and
        // compare, but never silently.
        if (warnings_)
          warnings_->push_back(source_ + ":" + std::to_string(line_of(key)) + ": " + full +
                               ": ignored, " + why_not_for(k, why_not, subject));
        continue;
      }
      std::string best;
      std::size_t best_d = 3;
      for (const auto& cand : known) {
        std::size_t d = edit_distance(k, cand);
        if (d < best_d) best_d = d, best = cand;
      }
      std::string msg = "unknown key '" + k + "'";
      if (!best.empty()) msg += " (did you mean '" + best + "'?)";
      msg += ", expected one of: " + list(allowed);
      fail(key, full, msg);
    }
  }

  std::string why_not_for(const std::string& key, const std::string& algorithm,
                          const std::string& subject) const {
    std::vector<std::string> users;
    for (AlgorithmKind kind : all_algorithms) {
      const std::vector<std::string> keys = keys_of(kind);
      if (std::find(keys.begin(), keys.end(), key) != keys.end() ||
          (key == "gain_structure" && is_kalman(kind)))  // a group's key
        users.emplace_back(to_string(kind));
    }
    const std::string tail = " and " + subject + " uses " + algorithm;
    if (users == std::vector<std::string>{"adaptive", "fixed_gain", "kalman"})
      return "it applies only to the Kalman-filter algorithms (adaptive, fixed_gain, kalman)" +
             tail;
    if (users.size() == 1) return "it applies only to algorithm " + users[0] + tail;
    std::string names;
    for (std::size_t i = 0; i < users.size(); ++i)
      names += (i == 0 ? "" : i + 1 == users.size() ? " and " : ", ") + users[i];
    return "it applies only to algorithms " + names + tail;
  }

  /// A quoted scalar ("500", '0.1') is text, never a number or a boolean.
  void require_plain(const YAML::Node& node, const std::string& key, const char* expected) const {
    if (node.IsScalar() && node.Tag() == "!")
      fail(node, key,
           "got the quoted text '" + escape_for_message(node.Scalar()) + "', expected " + expected +
               " without quotes");
  }

  double number(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "got " + shown(node) + ", expected a number");
    require_plain(node, key, "a number");
    auto v = parse_number(node.Scalar());
    if (!v) fail(node, key, "'" + node.Scalar() + "' is not a number, expected a number");
    if (!std::isfinite(*v))
      fail(node, key, "'" + node.Scalar() + "' is not finite, expected a finite number");
    return *v;
  }

  /// A value whose range the library checks (one source of truth): `check(v)` throws
  /// ilc::InvalidArgument, which comes back prefixed with the file, the line and the key path.
  template <class Check>
  double library_checked(const YAML::Node& node, const std::string& key, Check&& check) const {
    const double v = number(node, key);
    try {
      check(v);
    } catch (const ilc::InvalidArgument& e) {
      fail(node, key, "value " + node.Scalar() + " is out of range (" + e.what() + ")");
    }
    return v;
  }

  double number_in(const YAML::Node& node, const std::string& key, double lo, bool lo_open,
                   double hi, bool hi_open, const std::string& expected) const {
    double v = number(node, key);
    bool ok = (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
    if (!ok) fail(node, key, "value " + node.Scalar() + " is out of range, expected " + expected);
    return v;
  }

  long long integer(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "got " + shown(node) + ", expected an integer");
    require_plain(node, key, "an integer");
    auto v = parse_integer(node.Scalar());
    if (!v) fail(node, key, "'" + node.Scalar() + "' is not an integer, expected an integer");
    return *v;
  }

  std::string text(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar() || node.Scalar().empty())
      fail(node, key, "got " + shown(node) + ", expected a text value");
    return node.Scalar();
  }

  bool boolean(const YAML::Node& node, const std::string& key) const {
    require_plain(node, key, "true or false");
    if (node.IsScalar()) {
      const std::string& s = node.Scalar();
      if (s == "true" || s == "yes" || s == "on") return true;
      if (s == "false" || s == "no" || s == "off") return false;
    }
    fail(node, key, "got " + shown(node) + ", expected true or false");
  }

  std::vector<double> numbers(const YAML::Node& node, const std::string& key) const {
    if (!node.IsSequence() || node.size() == 0)
      fail(node, key,
           "got " + shown(node) + ", expected a non-empty list of numbers like [1.0, -0.9]");
    std::vector<double> out;
    for (std::size_t i = 0; i < node.size(); ++i)
      out.push_back(number(node[i], key + "[" + std::to_string(i) + "]"));
    return out;
  }

  void require_map(const YAML::Node& node, const std::string& key,
                   const std::string& example) const {
    if (!node.IsMap())
      fail(node, key, "got " + shown(node) + ", expected a mapping like " + example);
  }

  FilterSpec filter(const YAML::Node& node, const std::string& key) const {
    require_map(node, key, "{order: 2, cutoff: 0.2}");
    check_keys(node, key, filter_keys, filter_keys, "");
    FilterSpec f;
    if (!node["order"]) fail(node, key, "missing key 'order', expected the Butterworth order 1..8");
    if (!node["cutoff"])
      fail(node, key, "missing key 'cutoff', expected a fraction of Nyquist in (0, 1)");
    const long long order = integer(node["order"], key + ".order");
    try {
      ilc::butterworth(static_cast<int>(std::clamp<long long>(order, -1, 1000)), 0.5);
    } catch (const ilc::InvalidArgument& e) {
      fail(node["order"], key + ".order",
           "value " + node["order"].Scalar() + " is out of range (" + e.what() + ")");
    }
    f.order = static_cast<int>(order);
    f.cutoff =
        library_checked(node["cutoff"], key + ".cutoff", [](double c) { ilc::butterworth(2, c); });
    return f;
  }

 private:
  std::string source_;
  std::vector<std::string>* warnings_;
};

AlgorithmKind parse_algorithm(const Reader& r, const YAML::Node& node, const std::string& key) {
  const std::string s = r.text(node, key);
  if (s == "adaptive") return AlgorithmKind::adaptive;
  if (s == "fixed_gain") return AlgorithmKind::fixed_gain;
  if (s == "kalman") return AlgorithmKind::kalman;
  if (s == "traditional") return AlgorithmKind::traditional;
  if (s == "norm_optimal") return AlgorithmKind::norm_optimal;
  if (s == "gradient") return AlgorithmKind::gradient;
  if (s == "inverse") return AlgorithmKind::inverse;
  if (s == "pd") return AlgorithmKind::pd;
  if (s == "model_free") return AlgorithmKind::model_free;
  r.fail(node, key,
         "unknown algorithm '" + s +
             "', expected adaptive, fixed_gain, kalman, traditional, norm_optimal, gradient, "
             "inverse, pd or model_free");
}

ilc::Backend parse_backend(const Reader& r, const YAML::Node& node, const std::string& key) {
  const std::string s = r.text(node, key);
  if (s == "auto") return ilc::Backend::automatic;
  if (s == "dense") return ilc::Backend::dense;
  if (s == "structured") return ilc::Backend::structured;
  r.fail(node, key, "unknown backend '" + s + "', expected auto, dense or structured");
}

/// Why an axis name cannot be a CSV column header (the tool must read its own files back), or
/// empty when it can.
std::string bad_name(const std::string& s) {
  if (s.empty()) return "is empty";
  if (s == "time") return "is 'time', the name of the optional time column";
  if (parse_number(s)) return "reads as a number, and a header of numbers is taken for a data row";
  if (s.find("\xEF\xBB\xBF") != std::string::npos) return "holds a byte order mark";
  for (char c : s) {
    const auto b = static_cast<unsigned char>(c);
    if (b < 0x20 || b == 0x7f) return "holds a control character";
    if (c == ',') return "holds a comma, the CSV separator";
    if (c == '"' || c == '\'') return "holds a quote";
    if (c == ' ') return "holds a space (header fields are trimmed)";
  }
  return {};
}

/// The poles of G(q) = B(q^-1) / A(q^-1): the roots of a0 z^m + a1 z^(m-1) + ... + am, as the
/// eigenvalues of its companion matrix.
Eigen::VectorXcd model_poles(const std::vector<double>& den) {
  std::size_t m = den.size() - 1;
  while (m > 0 && den[m] == 0.0) --m;  // trailing zeros: poles at 0
  Eigen::MatrixXd C =
      Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(m), static_cast<Eigen::Index>(m));
  for (std::size_t j = 0; j < m; ++j) C(0, static_cast<Eigen::Index>(j)) = -den[j + 1] / den[0];
  for (std::size_t i = 1; i < m; ++i)
    C(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(i - 1)) = 1.0;
  Eigen::VectorXcd poles =
      m ? Eigen::VectorXcd(Eigen::EigenSolver<Eigen::MatrixXd>(C, false).eigenvalues())
        : Eigen::VectorXcd();
  const auto zeros = static_cast<Eigen::Index>(den.size() - 1 - m);
  Eigen::VectorXcd all(poles.size() + zeros);
  all << poles, Eigen::VectorXcd::Zero(zeros);
  return all;
}

std::string format_complex(std::complex<double> z) {
  if (z.imag() == 0.0) return format_number(z.real());
  return format_number(z.real()) + (z.imag() < 0 ? "-" : "+") + format_number(std::abs(z.imag())) +
         "i";
}

}  // namespace

std::string_view to_string(AlgorithmKind kind) {
  switch (kind) {
    case AlgorithmKind::adaptive:
      return "adaptive";
    case AlgorithmKind::fixed_gain:
      return "fixed_gain";
    case AlgorithmKind::kalman:
      return "kalman";
    case AlgorithmKind::traditional:
      return "traditional";
    case AlgorithmKind::norm_optimal:
      return "norm_optimal";
    case AlgorithmKind::gradient:
      return "gradient";
    case AlgorithmKind::inverse:
      return "inverse";
    case AlgorithmKind::pd:
      return "pd";
    case AlgorithmKind::model_free:
      return "model_free";
  }
  return "?";
}

bool is_kalman(AlgorithmKind kind) {
  return kind == AlgorithmKind::adaptive || kind == AlgorithmKind::fixed_gain ||
         kind == AlgorithmKind::kalman;
}

bool needs_model(AlgorithmKind kind) {
  return kind != AlgorithmKind::traditional && kind != AlgorithmKind::pd &&
         kind != AlgorithmKind::model_free;
}

bool takes_constraints(AlgorithmKind kind) {
  return is_kalman(kind) || kind == AlgorithmKind::norm_optimal;
}

std::vector<std::string> Job::axis_names() const {
  std::vector<std::string> out;
  for (const auto& a : axes) out.push_back(a.name);
  return out;
}

std::optional<std::size_t> Job::group_of(std::size_t axis) const {
  for (std::size_t g = 0; g < groups.size(); ++g)
    for (int a : groups[g].axes)
      if (static_cast<std::size_t>(a) == axis) return g;
  return std::nullopt;
}

namespace {

/// Where a YAML document starts and where its first node is (an event handler that builds
/// nothing).
class DocumentMarks final : public YAML::EventHandler {
 public:
  bool started = false;
  YAML::Mark start, content;
  void OnDocumentStart(const YAML::Mark& mark) override {
    started = true;
    start = content = mark;
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& mark, YAML::anchor_t) override { first(mark); }
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t) override { first(mark); }
  void OnScalar(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                const std::string&) override {
    first(mark);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {
    first(mark);
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {
    first(mark);
  }
  void OnMapEnd() override {}

 private:
  bool seen_ = false;
  void first(const YAML::Mark& mark) {
    if (!seen_) content = mark;
    seen_ = true;
  }
};

/// The one document of a job file (a second document is an error: its keys would be lost).
/// Not YAML::LoadAll: yaml-cpp 0.7 loops forever in it when the parser stops advancing on a
/// token it cannot place (a stray ',' at the start of the file; found by the fuzzer). The first
/// document is loaded, then one more document is asked for: a "second document" that starts
/// where the first one did is the parser not advancing.
YAML::Node load_document(const std::string& yaml_text, const std::string& source) {
  try {
    YAML::Node doc = YAML::Load(yaml_text);
    std::istringstream in(yaml_text);
    YAML::Parser parser(in);
    DocumentMarks first, second;
    if (parser.HandleNextDocument(first) && parser.HandleNextDocument(second) && second.started) {
      if (second.start.pos <= first.start.pos)
        throw InputError(source +
                         ":1:1: YAML syntax error: content the parser cannot place at "
                         "the start of the file (a stray ',', ']' or '}'?), expected a mapping "
                         "of the job's keys");
      throw InputError(source + ":" + std::to_string(std::max(1, second.content.line + 1)) +
                       ": a second YAML document, expected one job per file (remove the '---' "
                       "line)");
    }
    return doc;
  } catch (const YAML::Exception& e) {
    throw InputError(source + ":" + std::to_string(e.mark.line + 1) + ":" +
                     std::to_string(e.mark.column + 1) +
                     ": YAML syntax error: " + escape_for_message(e.msg));
  }
}

/// The top-level keys: samples, sample_time, time_column (axes are parsed by parse_axis).
/// Returns the default of diverge_after for the axes.
int parse_top_level(const Reader& r, const YAML::Node& root, Job& job) {
  if (!root["samples"])
    r.fail(root, "samples",
           "missing key, expected the number of samples per trial (an integer >= 2)");
  {
    const YAML::Node s = root["samples"];
    long long n = r.integer(s, "samples");
    if (n < 2)
      r.fail(s, "samples", "value " + s.Scalar() + " is out of range, expected an integer >= 2");
    if (n > 100'000'000)
      r.fail(s, "samples", "value " + s.Scalar() + " is out of range, expected at most 100000000");
    job.samples = static_cast<long>(n);
  }
  if (root["sample_time"])
    job.sample_time = r.number_in(root["sample_time"], "sample_time", 0.0, true, HUGE_VAL, false,
                                  "a time in seconds > 0");
  if (root["time_column"]) {
    job.time_column = r.boolean(root["time_column"], "time_column");
    if (job.time_column && !job.sample_time)
      r.fail(root["time_column"], "time_column",
             "needs sample_time, expected sample_time to be given too");
  }
  int diverge_default = 3;
  if (root["diverge_after"]) {
    long long d = r.integer(root["diverge_after"], "diverge_after");
    if (d < 1 || d > 1'000'000)
      r.fail(
          root["diverge_after"], "diverge_after",
          "value " + root["diverge_after"].Scalar() + " is out of range, expected an integer >= 1");
    diverge_default = static_cast<int>(d);
  }
  return diverge_default;
}

/// One transfer function {num, den} at key mk (den defaults to [1]): den[0] != 0 and every pole
/// inside the unit circle; a numerator of zeros only when allow_zero (a group's off-diagonal
/// entry of a decoupled pair).
void parse_transfer_function(const Reader& r, const YAML::Node& m, const std::string& mk,
                             bool allow_zero, std::vector<double>& num, std::vector<double>& den) {
  r.require_map(m, mk, "{num: [0.0, 0.1], den: [1.0, -0.9]}");
  r.check_keys(m, mk, model_keys, model_keys, "");
  if (!m["num"])
    r.fail(m, mk + ".num", "missing key, expected the numerator coefficients in powers of q^-1");
  num = r.numbers(m["num"], mk + ".num");
  if (m["den"])
    den = r.numbers(m["den"], mk + ".den");
  else
    den = {1.0};
  if (den[0] == 0.0) r.fail(m["den"], mk + ".den", "leading coefficient 0, expected den[0] != 0");
  if (!allow_zero && std::all_of(num.begin(), num.end(), [](double c) { return c == 0.0; }))
    r.fail(m["num"], mk + ".num",
           "all coefficients are 0, expected a model with a nonzero numerator");
  // An unstable model makes the lifted G (and every u_{k+1}) overflow.
  const Eigen::VectorXcd poles = model_poles(den);
  for (Eigen::Index i = 0; i < poles.size(); ++i)
    if (!(std::abs(poles[i]) < 1.0))
      r.fail(m["den"], mk + ".den",
             "pole " + format_complex(poles[i]) + " (|pole| " + format_number(std::abs(poles[i])) +
                 ") is on or outside the unit circle, expected a stable model (every pole inside "
                 "|q| < 1)");
}

/// G(q) of a Kalman-family axis: num, den, and a stable model (poles inside the unit circle).
void parse_model(const Reader& r, const YAML::Node& ax, const std::string& path, AxisSpec& a) {
  const std::string mk = path + ".model";
  if (!ax["model"])
    r.fail(ax, mk,
           "missing key 'model', expected G(q) as {num: [...], den: [...]} in powers of q^-1");
  parse_transfer_function(r, ax["model"], mk, false, a.num, a.den);
}

/// The keys of the Kalman-filter algorithms besides the model (an axis's or a group's): zeta,
/// weight_filter, p0, r_n (unless the caller reads it), r_delta_d, delta_g, kappa (fixed_gain),
/// backend. Each range is the library's (KalmanOptions::validate, LqWeights::validate).
void parse_kalman_keys(const Reader& r, const YAML::Node& ax, const std::string& path,
                       bool with_r_n, AxisSpec& a) {
  auto kalman = [](auto set) {
    return [set](double v) {
      ilc::KalmanOptions o;
      set(o, v);
      o.validate();
    };
  };
  auto weights = [](auto set) {
    return [set](double v) {
      ilc::LqWeights w;
      set(w, v);
      w.validate(2);
    };
  };
  if (ax["zeta"])
    a.zeta = r.library_checked(ax["zeta"], path + ".zeta",
                               weights([](ilc::LqWeights& w, double v) { w.zeta = v; }));
  if (ax["weight_filter"]) a.weight_filter = r.filter(ax["weight_filter"], path + ".weight_filter");
  if (ax["p0"])
    a.p0 = r.library_checked(ax["p0"], path + ".p0",
                             kalman([](ilc::KalmanOptions& o, double v) { o.p0 = v; }));
  if (with_r_n && ax["r_n"])
    a.r_n = r.library_checked(ax["r_n"], path + ".r_n",
                              kalman([](ilc::KalmanOptions& o, double v) { o.r_n = v; }));
  if (ax["r_delta_d"])
    a.r_delta_d =
        r.library_checked(ax["r_delta_d"], path + ".r_delta_d",
                          kalman([](ilc::KalmanOptions& o, double v) { o.r_delta_d = v; }));
  if (ax["delta_g"])
    a.delta_g = r.library_checked(ax["delta_g"], path + ".delta_g",
                                  weights([](ilc::LqWeights& w, double v) { w.delta_g = v; }));
  if (ax["kappa"] && a.algorithm == AlgorithmKind::fixed_gain)
    a.kappa =
        r.library_checked(ax["kappa"], path + ".kappa", kalman([](ilc::KalmanOptions& o, double v) {
                            o.rule = ilc::GainRule::fixed;
                            o.kappa = v;
                          }));
  if (ax["backend"]) a.backend = parse_backend(r, ax["backend"], path + ".backend");
}

/// The keys of norm_optimal, gradient, inverse and pd (docs/algorithms.md). Each range is the
/// library's (NormOptimalOptions, GradientOptions, InverseIlc, PdOptions).
void parse_family(const Reader& r, const YAML::Node& ax, const std::string& path, const Job& job,
                  AxisSpec& a, bool with_model = true) {
  if (with_model &&
      (needs_model(a.algorithm) || (a.algorithm == AlgorithmKind::model_free && ax["model"])))
    parse_model(r, ax, path, a);
  if (ax["backend"]) a.backend = parse_backend(r, ax["backend"], path + ".backend");
  if (ax["q_filter"]) a.q_filter = r.filter(ax["q_filter"], path + ".q_filter");
  switch (a.algorithm) {
    case AlgorithmKind::norm_optimal: {
      // Each weight alone (the others at values that pass); their sum is checked below.
      auto weight = [&](const char* key, double ilc::NormOptimalOptions::*member, double& value) {
        if (!ax[key]) return;
        value = r.library_checked(ax[key], path + "." + key, [member](double v) {
          ilc::NormOptimalOptions o;
          o.input_weight = 1.0;
          o.*member = v;
          o.validate();
        });
      };
      weight("error_weight", &ilc::NormOptimalOptions::error_weight, a.error_weight);
      weight("input_weight", &ilc::NormOptimalOptions::input_weight, a.input_weight);
      weight("change_weight", &ilc::NormOptimalOptions::change_weight, a.change_weight);
      if (!(a.input_weight + a.change_weight > 0.0))
        r.fail(ax[ax["change_weight"] ? "change_weight" : "input_weight"],
               path + (ax["change_weight"] ? ".change_weight" : ".input_weight"),
               "input_weight and change_weight are both 0, expected input_weight + change_weight "
               "> 0");
      if (ax["weight_filter"])
        a.weight_filter = r.filter(ax["weight_filter"], path + ".weight_filter");
      break;
    }
    case AlgorithmKind::gradient:
      if (ax["step"]) {
        const YAML::Node s = ax["step"];
        if (s.IsScalar() && s.Tag() != "!" && s.Scalar() == "steepest") {
          a.step.reset();
        } else {
          if (s.IsScalar() && !parse_number(s.Scalar()) && s.Tag() != "!")
            r.fail(s, path + ".step",
                   "'" + escape_for_message(s.Scalar()) +
                       "' is neither a number nor steepest, expected a step beta > 0 or steepest");
          a.step = r.library_checked(s, path + ".step", [](double v) {
            ilc::GradientOptions o;
            o.beta = v;
            o.validate();
          });
        }
      }
      break;
    case AlgorithmKind::inverse:
      if (ax["gain"])
        a.gain = r.library_checked(ax["gain"], path + ".gain",
                                   [](double v) { ilc::require_positive(v, "gain"); });
      break;
    case AlgorithmKind::pd: {
      if (ax["kp"]) a.kp = r.number(ax["kp"], path + ".kp");
      if (ax["kd"]) a.kd = r.number(ax["kd"], path + ".kd");
      if (a.kp == 0.0 && a.kd == 0.0)
        r.fail(ax[ax["kd"] ? "kd" : "kp"], path + (ax["kd"] ? ".kd" : ".kp"),
               "kp and kd are both 0, expected at least one nonzero gain");
      if (ax["shift"]) {
        const YAML::Node s = ax["shift"];
        const long long v = r.integer(s, path + ".shift");
        if (v <= -job.samples || v >= job.samples)
          r.fail(s, path + ".shift",
                 "value " + s.Scalar() + " is out of range, expected |shift| < samples (" +
                     std::to_string(job.samples) + ")");
        a.shift = static_cast<int>(v);
      }
      break;
    }
    case AlgorithmKind::model_free: {
      // Each range is the library's (ModelFreeOptions::validate).
      auto option = [&](const char* key, double ilc::ModelFreeOptions::*member, double& value) {
        if (!ax[key]) return;
        const YAML::Node node = ax[key];
        if (node.IsScalar() && node.Tag() != "!" && !parse_number(node.Scalar()))
          r.fail(node, path + "." + key,
                 "'" + escape_for_message(node.Scalar()) + "' is not a number, expected " + key +
                     " > 0 (model_free has no steepest rule)");
        value = r.library_checked(node, path + "." + key, [member](double v) {
          ilc::ModelFreeOptions o;
          o.*member = v;
          o.validate();
        });
      };
      option("alpha", &ilc::ModelFreeOptions::alpha, a.alpha);
      option("step", &ilc::ModelFreeOptions::step, a.mf_step);
      break;
    }
    default:
      break;
  }
}

/// `constraints: {u_min, u_max, du_max}` (ilc::InputConstraints; each bound optional, at least
/// one given). They must lie inside the safety clamp u_max / du_max of the same axis: the clamp
/// would otherwise cut the constrained optimum back to a point that is not optimal.
void parse_constraints(const Reader& r, const YAML::Node& ax, const std::string& path,
                       AxisSpec& a) {
  const std::string ck = path + ".constraints";
  const YAML::Node c = ax["constraints"];
  r.require_map(c, ck, "{u_min: -1, u_max: 1, du_max: 0.2}");
  r.check_keys(c, ck, constraint_keys, constraint_keys, "");
  if (!c["u_min"] && !c["u_max"] && !c["du_max"])
    r.fail(c, ck, "no bound given, expected at least one of u_min, u_max, du_max");
  ilc::InputConstraints box;
  auto bound = [&](const char* key, std::optional<double> ilc::InputConstraints::*member) {
    if (!c[key]) return;
    box.*member = r.library_checked(c[key], ck + "." + key, [member](double v) {
      ilc::InputConstraints one;
      one.*member = v;
      one.validate();
    });
  };
  bound("u_min", &ilc::InputConstraints::u_min);
  bound("u_max", &ilc::InputConstraints::u_max);
  bound("du_max", &ilc::InputConstraints::du_max);
  if (box.u_min && box.u_max && !(*box.u_min < *box.u_max))
    r.fail(c["u_max"], ck + ".u_max",
           "value " + c["u_max"].Scalar() + " is not above u_min " + c["u_min"].Scalar() +
               ", expected u_min < u_max");
  const std::string clamp = " is outside the safety clamp ";
  const std::string why =
      ", expected constraints inside the clamp (it would cut the constrained optimum back to an "
      "input that is not optimal)";
  if (a.u_max && box.u_max && *box.u_max > *a.u_max)
    r.fail(c["u_max"], ck + ".u_max",
           "value " + c["u_max"].Scalar() + clamp + "u_max " + format_number(*a.u_max) + why);
  if (a.u_max && box.u_min && *box.u_min < -*a.u_max)
    r.fail(c["u_min"], ck + ".u_min",
           "value " + c["u_min"].Scalar() + clamp + "u_max " + format_number(*a.u_max) +
               " (|u| <= " + format_number(*a.u_max) + ")" + why);
  if (a.du_max && box.du_max && *box.du_max > *a.du_max)
    r.fail(c["du_max"], ck + ".du_max",
           "value " + c["du_max"].Scalar() + clamp + "du_max " + format_number(*a.du_max) + why);
  if (c["max_iterations"]) {
    const long long m = r.integer(c["max_iterations"], ck + ".max_iterations");
    if (m < 1 || m > 100000000)
      r.fail(c["max_iterations"], ck + ".max_iterations",
             "value " + c["max_iterations"].Scalar() +
                 " is out of range, expected an integer from 1 to 100000000 (products with Q^-1)");
    a.qp_max_iterations = static_cast<long>(m);
  }
  a.constraints = box;
}

/// The QP options of a constrained axis of n samples: `constraints.max_iterations`, or by
/// default 3e8 / n products with Q^-1, at least 300 and at most 50 000.
ilc::QpOptions qp_options(const AxisSpec& a, Eigen::Index n) {
  ilc::QpOptions o;
  // The default budget: 3e8 sample-products (about 300 products at n = 10^6, 10-25 s of CPU
  // there), at least 300 and at most the library's 50 000 (docs/job-file.md).
  o.max_iterations = a.qp_max_iterations.value_or(
      std::clamp<long>(300000000L / static_cast<long>(std::max<Eigen::Index>(n, 1)), 300L, 50000L));
  return o;
}

/// Which group an axis is listed in, from a first look at `groups:` before the axes are read
/// (the groups themselves are validated after the axes).
struct GroupedAxis {
  std::size_t group = 0;
  std::string group_name;  ///< as written (may be empty: the group's own check reports it)
  std::string where() const {
    const std::string index = "groups[" + std::to_string(group) + "]";
    return group_name.empty() ? index : "group " + group_name + " (" + index + ")";
  }
};
using GroupedAxes = std::map<std::string, GroupedAxis>;

/// The axis names of `axes:` as written (before the axes are parsed).
std::vector<std::string> written_axis_names(const YAML::Node& axes) {
  std::vector<std::string> names;
  for (const YAML::Node& ax : axes)
    names.push_back(ax.IsMap() && ax["name"] && ax["name"].IsScalar() ? ax["name"].Scalar() : "");
  return names;
}

/// A first look at `groups:` before the axes are read: the group of each grouped axis, with
/// each group's `axes:` list checked (names from `axes:`, at least 2, each once and in at most
/// one group). The rest of each group is parsed by parse_group after the axes.
GroupedAxes grouped_axes(const Reader& r, const YAML::Node& root) {
  GroupedAxes out;
  const YAML::Node groups = root["groups"];
  if (!groups) return out;
  if (!groups.IsSequence())
    r.fail(groups, "groups", "got " + r.shown(groups) + ", expected a list of groups");
  const std::vector<std::string> names = written_axis_names(root["axes"]);
  for (std::size_t i = 0; i < groups.size(); ++i) {
    const YAML::Node g = groups[i];
    const std::string path = "groups[" + std::to_string(i) + "]";
    r.require_map(g, path,
                  "{name: arm, axes: [joint2, joint3], model: {transfer: [[...], [...]]}}");
    const std::string name = g["name"] && g["name"].IsScalar() ? g["name"].Scalar() : "";
    const std::string ak = path + ".axes";
    if (!g["axes"]) r.fail(g, ak, "missing key, expected the list of the group's axes by name");
    const YAML::Node axes = g["axes"];
    if (!axes.IsSequence())
      r.fail(axes, ak,
             "got " + r.shown(axes) + ", expected a list of axis names like [joint2, joint3]");
    if (axes.size() < 2)
      r.fail(axes, ak,
             "got " + std::to_string(axes.size()) +
                 " axes, expected at least 2 (a group couples axes; an axis alone is learned "
                 "outside every group)");
    std::set<std::string> listed;
    for (std::size_t j = 0; j < axes.size(); ++j) {
      const std::string key = ak + "[" + std::to_string(j) + "]";
      const std::string axis = r.text(axes[j], key);
      if (std::find(names.begin(), names.end(), axis) == names.end())
        r.fail(axes[j], key,
               "unknown axis '" + escape_for_message(axis) + "', expected one of: " + list(names));
      if (!listed.insert(axis).second)
        r.fail(axes[j], key, "axis " + axis + " listed twice, expected each axis once");
      const auto [it, fresh] = out.emplace(axis, GroupedAxis{i, name});
      if (!fresh)
        r.fail(axes[j], key,
               "axis " + axis + " is in " + it->second.where() +
                   " already, expected each axis in at most one group");
    }
  }
  return out;
}

AxisSpec parse_axis(const Reader& r, const YAML::Node& ax, std::size_t i, const Job& job,
                    int diverge_default, const GroupedAxes& groups) {
  std::vector<std::string> all_axis_keys = common_axis_keys;
  for (AlgorithmKind kind : all_algorithms)
    for (const std::string& k : keys_of(kind))
      if (std::find(all_axis_keys.begin(), all_axis_keys.end(), k) == all_axis_keys.end())
        all_axis_keys.push_back(k);
  const std::string path = "axes[" + std::to_string(i) + "]";
  r.require_map(ax, path, "{name: joint1, model: {num: [0, 0.1], den: [1, -0.9]}}");
  AxisSpec a;
  a.line = line_of(ax);
  a.diverge_after = diverge_default;
  if (!ax["name"]) r.fail(ax, path, "missing key 'name', expected the axis name (its CSV column)");
  if (ax["name"].IsScalar() && ax["name"].Scalar().empty())
    r.fail(ax["name"], path + ".name",
           "'' is not a valid column name (it is empty), expected a name");
  a.name = r.text(ax["name"], path + ".name");
  if (const std::string why = bad_name(a.name); !why.empty())
    r.fail(ax["name"], path + ".name",
           "'" + escape_for_message(a.name) + "' is not a valid column name (it " + why +
               "), expected a name without commas, quotes or spaces, other than 'time'");
  for (const auto& other : job.axes)
    if (other.name == a.name)
      r.fail(ax["name"], path + ".name",
             "axis name '" + a.name + "' used twice, expected unique names");
  a.label = path + " (" + a.name + ")";
  const auto group = groups.find(a.name);
  const bool grouped = group != groups.end();
  if (grouped) {
    // A learning key here would be ignored or contradict the group's: refused, naming the group.
    for (auto it = ax.begin(); it != ax.end(); ++it) {
      const std::string k = it->first.IsScalar() ? it->first.Scalar() : std::string();
      if (std::find(grouped_axis_keys.begin(), grouped_axis_keys.end(), k) ==
              grouped_axis_keys.end() &&
          std::find(all_axis_keys.begin(), all_axis_keys.end(), k) != all_axis_keys.end())
        r.fail(
            it->first, a.label + ": " + k,
            "the axis is learned in " + group->second.where() + ", expected the key on the group");
    }
    r.check_keys(ax, path, grouped_axis_keys, grouped_axis_keys, "");
  } else if (ax["algorithm"]) {
    a.algorithm = parse_algorithm(r, ax["algorithm"], path + ".algorithm");
  }

  const bool kalman_family = is_kalman(a.algorithm);
  if (!grouped) {
    std::vector<std::string> allowed = common_axis_keys;
    for (const std::string& k : keys_of(a.algorithm)) allowed.push_back(k);
    r.check_keys(ax, path, allowed, all_axis_keys, std::string(to_string(a.algorithm)));
  }
  for (auto it = ax.begin(); it != ax.end(); ++it)
    a.key_lines[it->first.Scalar()] = line_of(it->first);

  if (ax["reference"]) a.reference = r.text(ax["reference"], path + ".reference");
  if (grouped) {
    // The learning keys are the group's; nothing else is read here.
  } else if (kalman_family) {
    parse_model(r, ax, path, a);
    parse_kalman_keys(r, ax, path, true, a);
  } else if (a.algorithm != AlgorithmKind::traditional) {
    parse_family(r, ax, path, job, a);
  } else {
    if (ax["q_filter"]) a.q_filter = r.filter(ax["q_filter"], path + ".q_filter");
    const std::string lk = path + ".l_filter";
    if (!ax["l_filter"])
      r.fail(ax, lk,
             "missing key 'l_filter', expected {gain: 0.9, shift: 4} for algorithm traditional");
    const YAML::Node l = ax["l_filter"];
    r.require_map(l, lk, "{gain: 0.9, shift: 4}");
    r.check_keys(l, lk, l_filter_keys, l_filter_keys, "");
    if (!l["gain"]) r.fail(l, lk + ".gain", "missing key, expected the learning gain");
    a.l_gain = r.number(l["gain"], lk + ".gain");
    if (l["shift"]) {
      long long s = r.integer(l["shift"], lk + ".shift");
      if (s <= -job.samples || s >= job.samples)
        r.fail(l["shift"], lk + ".shift",
               "value " + l["shift"].Scalar() + " is out of range, expected |shift| < samples (" +
                   std::to_string(job.samples) + ")");
      a.l_shift = static_cast<int>(s);
    }
  }
  if (ax["u_max"])
    a.u_max =
        r.number_in(ax["u_max"], path + ".u_max", 0.0, true, HUGE_VAL, false, "a bound > 0 on |u|");
  if (ax["du_max"])
    a.du_max = r.number_in(ax["du_max"], path + ".du_max", 0.0, true, HUGE_VAL, false,
                           "a bound > 0 on the change of u between trials");
  if (ax["diverge_after"]) {
    long long d = r.integer(ax["diverge_after"], path + ".diverge_after");
    if (d < 1 || d > 1'000'000)
      r.fail(
          ax["diverge_after"], path + ".diverge_after",
          "value " + ax["diverge_after"].Scalar() + " is out of range, expected an integer >= 1");
    a.diverge_after = static_cast<int>(d);
  }
  if (ax["diverge_policy"]) {
    const std::string policy = r.text(ax["diverge_policy"], path + ".diverge_policy");
    if (policy == "warn")
      a.diverge_policy = ilc::WatchdogPolicy::warn;
    else if (policy == "refuse")
      a.diverge_policy = ilc::WatchdogPolicy::refuse;
    else
      r.fail(ax["diverge_policy"], path + ".diverge_policy",
             "unknown policy '" + escape_for_message(policy) + "', expected warn or refuse");
  }
  if (!grouped && ax["constraints"] && takes_constraints(a.algorithm))
    parse_constraints(r, ax, path, a);
  return a;
}

// ---- groups: coupled axes learned together (issue 15) ---------------------------------------

const std::vector<AlgorithmKind> group_algorithms = {
    AlgorithmKind::adaptive,     AlgorithmKind::fixed_gain, AlgorithmKind::kalman,
    AlgorithmKind::norm_optimal, AlgorithmKind::gradient,   AlgorithmKind::inverse};
const std::vector<std::string> group_model_keys = {"transfer", "A", "B", "C", "D"};

/// The keys of a group learned by `kind` (besides name, axes, algorithm): the axis's keys of
/// that algorithm without constraints, and gain_structure for the Kalman-filter algorithms.
std::vector<std::string> group_keys_of(AlgorithmKind kind) {
  std::vector<std::string> out = {"name", "axes", "algorithm"};
  for (const std::string& k : keys_of(kind))
    if (k != "constraints") out.push_back(k);
  if (is_kalman(kind)) out.push_back("gain_structure");
  return out;
}

/// A matrix written as a list of rows of numbers, every row of the same length.
ilc::Matrix parse_matrix(const Reader& r, const YAML::Node& node, const std::string& key) {
  if (!node.IsSequence() || node.size() == 0 || !node[0].IsSequence())
    r.fail(node, key,
           "got " + r.shown(node) + ", expected a matrix as a list of rows like [[1, 0], [0, 1]]");
  const auto rows = static_cast<Eigen::Index>(node.size());
  const auto cols = static_cast<Eigen::Index>(node[0].size());
  ilc::Matrix M(rows, cols);
  for (std::size_t i = 0; i < node.size(); ++i) {
    const std::string rk = key + "[" + std::to_string(i) + "]";
    const std::vector<double> row = r.numbers(node[i], rk);
    if (static_cast<Eigen::Index>(row.size()) != cols)
      r.fail(node[i], rk,
             "row " + std::to_string(i) + " has " + std::to_string(row.size()) +
                 " entries, expected " + std::to_string(cols) + " (as row 0)");
    for (Eigen::Index j = 0; j < cols; ++j)
      M(static_cast<Eigen::Index>(i), j) = row[static_cast<std::size_t>(j)];
  }
  return M;
}

/// `model:` of a group of m axes: {transfer: m x m entries {num, den}} or a discrete state
/// space {A, B, C, D} (D optional, zeros), as a TransferMatrix.
ilc::TransferMatrix parse_group_model(const Reader& r, const YAML::Node& g, const std::string& path,
                                      int m) {
  const std::string mk = path + ".model";
  const std::string ms = std::to_string(m);
  if (!g["model"])
    r.fail(g, mk,
           "missing key 'model', expected {transfer: [[{num, den}, ...], ...]} (" + ms + " x " +
               ms + ", rows are outputs) or a state space {A, B, C, D}");
  const YAML::Node model = g["model"];
  r.require_map(model, mk, "{transfer: [[{num: [0, 0.1], den: [1, -0.9]}, {num: [0]}], ...]}");
  r.check_keys(model, mk, group_model_keys, group_model_keys, "");
  const bool state_space = model["A"] || model["B"] || model["C"] || model["D"];
  if (model["transfer"] && state_space)
    r.fail(model, mk, "both transfer and a state space given, expected one of the two");
  if (model["transfer"]) {
    const YAML::Node T = model["transfer"];
    const std::string tk = mk + ".transfer";
    if (!T.IsSequence() || T.size() != static_cast<std::size_t>(m))
      r.fail(T, tk,
             "got " + (T.IsSequence() ? std::to_string(T.size()) + " rows" : r.shown(T)) +
                 ", expected " + ms + " rows (one per axis of the group; rows are outputs)");
    std::vector<std::vector<ilc::TransferFunction>> entries(static_cast<std::size_t>(m));
    for (std::size_t i = 0; i < T.size(); ++i) {
      const std::string rk = tk + "[" + std::to_string(i) + "]";
      if (!T[i].IsSequence() || T[i].size() != static_cast<std::size_t>(m))
        r.fail(T[i], rk,
               "got " +
                   (T[i].IsSequence() ? std::to_string(T[i].size()) + " entries" : r.shown(T[i])) +
                   ", expected " + ms + " entries (one per axis of the group; columns are inputs)");
      bool all_zero = true;
      for (std::size_t j = 0; j < T[i].size(); ++j) {
        std::vector<double> num, den;
        parse_transfer_function(r, T[i][j], rk + "[" + std::to_string(j) + "]", true, num, den);
        all_zero =
            all_zero && std::all_of(num.begin(), num.end(), [](double c) { return c == 0.0; });
        entries[i].emplace_back(std::move(num), std::move(den));
      }
      if (all_zero)
        r.fail(T[i], rk,
               "every numerator of row " + std::to_string(i) +
                   " is 0, expected each output driven by at least one input");
    }
    return ilc::TransferMatrix(std::move(entries));
  }
  if (!state_space)
    r.fail(model, mk, "no transfer and no state space, expected transfer or A, B, C (and D)");
  for (const char* required : {"A", "B", "C"})
    if (!model[required])
      r.fail(model, mk + "." + required,
             "missing key, expected the state-space matrix " + std::string(required) +
                 " (x(t+1) = A x(t) + B u(t), y(t) = C x(t) + D u(t))");
  const ilc::Matrix A = parse_matrix(r, model["A"], mk + ".A");
  const ilc::Matrix B = parse_matrix(r, model["B"], mk + ".B");
  const ilc::Matrix C = parse_matrix(r, model["C"], mk + ".C");
  const Eigen::Index states = A.rows(), axes = m;
  auto size = [&](const char* name, const ilc::Matrix& M, Eigen::Index rows, Eigen::Index cols,
                  const std::string& why) {
    if (M.rows() != rows || M.cols() != cols)
      r.fail(model[name], mk + "." + name,
             "is " + std::to_string(M.rows()) + " x " + std::to_string(M.cols()) + ", expected " +
                 std::to_string(rows) + " x " + std::to_string(cols) + " (" + why + ")");
  };
  size("A", A, states, states, "square");
  size("B", B, states, axes, "the states of A by one input per axis");
  size("C", C, axes, states, "one output per axis by the states of A");
  ilc::Matrix D = ilc::Matrix::Zero(axes, axes);
  if (model["D"]) {
    D = parse_matrix(r, model["D"], mk + ".D");
    size("D", D, axes, axes, "one output per axis by one input per axis");
  }
  // The poles of every entry are the eigenvalues of A.
  const Eigen::VectorXcd eig = Eigen::EigenSolver<ilc::Matrix>(A, false).eigenvalues();
  for (Eigen::Index i = 0; i < eig.size(); ++i)
    if (!(std::abs(eig[i]) < 1.0))
      r.fail(model["A"], mk + ".A",
             "eigenvalue " + format_complex(eig[i]) + " (|eigenvalue| " +
                 format_number(std::abs(eig[i])) +
                 ") is on or outside the unit circle, expected a stable system (every eigenvalue "
                 "of A inside |z| < 1)");
  std::optional<ilc::TransferMatrix> G;
  try {
    G.emplace(ilc::TransferMatrix::from_state_space(A, B, C, D));
  } catch (const ilc::InvalidArgument& e) {
    r.fail(model, mk, e.what());
  }
  // As for a transfer matrix: every output driven by some input (zero rows of C and D give an
  // output that no input moves).
  for (int i = 0; i < G->outputs(); ++i) {
    bool all_zero = true;
    for (int j = 0; j < G->inputs(); ++j)
      for (double c : (*G)(i, j).num()) all_zero = all_zero && c == 0.0;
    if (all_zero)
      r.fail(model, mk,
             "output " + std::to_string(i) +
                 " of the state space is 0 for every input (C row and D row give a zero "
                 "transfer), expected each output driven by at least one input");
  }
  return std::move(*G);
}

GroupSpec parse_group(const Reader& r, const YAML::Node& g, std::size_t index, const Job& job) {
  const std::string path = "groups[" + std::to_string(index) + "]";
  r.require_map(g, path, "{name: arm, axes: [joint2, joint3], model: {transfer: [[...], [...]]}}");
  GroupSpec s;
  s.line = line_of(g);
  if (!g["name"]) r.fail(g, path, "missing key 'name', expected the group's name");
  s.name = r.text(g["name"], path + ".name");
  for (const GroupSpec& other : job.groups)
    if (other.name == s.name)
      r.fail(g["name"], path + ".name",
             "group name '" + escape_for_message(s.name) + "' used twice, expected unique names");
  s.label = path + " (" + s.name + ")";
  AxisSpec& a = s.design;
  if (g["algorithm"]) {
    a.algorithm = parse_algorithm(r, g["algorithm"], path + ".algorithm");
    if (std::find(group_algorithms.begin(), group_algorithms.end(), a.algorithm) ==
        group_algorithms.end())
      r.fail(g["algorithm"], path + ".algorithm",
             "'" + std::string(to_string(a.algorithm)) +
                 "' is not available for a group, expected adaptive, fixed_gain, kalman, "
                 "norm_optimal, gradient or inverse for a group");
  }
  // Keys that belong elsewhere get a message that says where.
  for (auto it = g.begin(); it != g.end(); ++it) {
    const std::string k = it->first.IsScalar() ? it->first.Scalar() : std::string();
    if (std::find(grouped_axis_keys.begin(), grouped_axis_keys.end(), k) !=
            grouped_axis_keys.end() &&
        k != "name")
      r.fail(it->first, path + "." + k,
             "a key of each axis, expected it on the group's axes (under axes:)");
    if (k == "constraints")
      r.fail(it->first, path + "." + k,
             "a group takes no constraints yet, expected u_max / du_max on its axes (the safety "
             "clamp) or the group's axes learned alone");
  }
  std::vector<std::string> known;
  for (AlgorithmKind kind : group_algorithms)
    for (const std::string& k : group_keys_of(kind))
      if (std::find(known.begin(), known.end(), k) == known.end()) known.push_back(k);
  r.check_keys(g, path, group_keys_of(a.algorithm), known, std::string(to_string(a.algorithm)),
               "this group");
  for (auto it = g.begin(); it != g.end(); ++it)
    s.key_lines[it->first.Scalar()] = line_of(it->first);

  // axes: checked by grouped_axes before the axes were parsed.
  const auto names = job.axis_names();
  for (const YAML::Node& axis : g["axes"])
    s.axes.push_back(
        static_cast<int>(std::find(names.begin(), names.end(), axis.Scalar()) - names.begin()));
  const int m = static_cast<int>(s.axes.size());
  s.model = parse_group_model(r, g, path, m);

  a.name = s.name;
  a.label = s.label;
  a.line = s.line;
  a.key_lines = s.key_lines;
  if (is_kalman(a.algorithm)) {
    if (g["gain_structure"]) {
      const std::string gs = r.text(g["gain_structure"], path + ".gain_structure");
      if (gs == "per_output")
        s.gain_structure = ilc::GainStructure::per_output;
      else if (gs == "scalar")
        s.gain_structure = ilc::GainStructure::scalar;
      else
        r.fail(g["gain_structure"], path + ".gain_structure",
               "unknown gain structure '" + escape_for_message(gs) +
                   "', expected per_output (one gain per output) or scalar (one gain for the "
                   "group)");
    }
    parse_kalman_keys(r, g, path, false, a);
    if (g["r_n"]) {
      const YAML::Node rn = g["r_n"];
      auto one = [&](const YAML::Node& node, const std::string& key) {
        return r.library_checked(node, key, [](double v) {
          ilc::KalmanOptions o;
          o.r_n = v;
          o.validate();
        });
      };
      s.r_n.clear();
      if (rn.IsSequence()) {
        if (s.gain_structure == ilc::GainStructure::scalar)
          r.fail(rn, path + ".r_n",
                 "a list with gain_structure scalar, expected one value (the scalar gain has one "
                 "r_n; per_output takes one per output)");
        if (rn.size() != static_cast<std::size_t>(m))
          r.fail(rn, path + ".r_n",
                 "got " + std::to_string(rn.size()) + " values, expected one value or " +
                     std::to_string(m) + " (one per output)");
        for (std::size_t i = 0; i < rn.size(); ++i)
          s.r_n.push_back(one(rn[i], path + ".r_n[" + std::to_string(i) + "]"));
      } else {
        s.r_n.push_back(one(rn, path + ".r_n"));
      }
      a.r_n = s.r_n.front();
    }
  } else {
    parse_family(r, g, path, job, a, false);
  }
  return s;
}

void parse_groups(const Reader& r, const YAML::Node& groups, Job& job) {
  for (std::size_t i = 0; i < groups.size(); ++i) {
    GroupSpec s = parse_group(r, groups[i], i, job);
    // The axis reports its group's algorithm (the store's column, `ilc check`).
    for (int axis : s.axes) job.axes[static_cast<std::size_t>(axis)].algorithm = s.design.algorithm;
    job.groups.push_back(std::move(s));
  }
}

}  // namespace

Job parse_job(const std::string& yaml_text, const std::string& source) {
  Job job;
  Reader r(source, &job.warnings);
  const YAML::Node root = load_document(yaml_text, source);
  if (!root.IsDefined() || root.IsNull())
    throw InputError(source + ":1: empty job file, expected a mapping with keys samples, axes");
  if (!root.IsMap())
    r.fail(root, "", "got " + r.shown(root) + ", expected a mapping with keys samples, axes");
  r.check_keys(root, "", top_keys, top_keys, "");
  job.source = source;
  const int diverge_default = parse_top_level(r, root, job);
  if (!root["axes"]) r.fail(root, "axes", "missing key, expected a list of axes");
  const YAML::Node axes = root["axes"];
  if (!axes.IsSequence() || axes.size() == 0)
    r.fail(axes, "axes", "got " + r.shown(axes) + ", expected a non-empty list of axes");
  const GroupedAxes grouped = grouped_axes(r, root);
  for (std::size_t i = 0; i < axes.size(); ++i)
    job.axes.push_back(parse_axis(r, axes[i], i, job, diverge_default, grouped));
  if (root["groups"]) parse_groups(r, root["groups"], job);
  // A model_free axis alternates nominal and adjoint trials, and a trial is one run of the
  // whole machine: every axis must take part in the same protocol (docs/job-file.md).
  const auto mf = std::find_if(job.axes.begin(), job.axes.end(), [](const AxisSpec& a) {
    return a.algorithm == AlgorithmKind::model_free;
  });
  if (mf != job.axes.end())
    for (std::size_t i = 0; i < job.axes.size(); ++i) {
      const AxisSpec& a = job.axes[i];
      if (a.algorithm == AlgorithmKind::model_free) continue;
      const YAML::Node node = axes[i]["algorithm"] ? axes[i]["algorithm"] : axes[i];
      r.fail(node, "axes[" + std::to_string(i) + "].algorithm",
             std::string(to_string(a.algorithm)) + " beside the model_free axis " + mf->name +
                 ", expected every axis model_free when one is (each nominal trial is followed "
                 "by an adjoint trial of the whole machine)");
    }
  return job;
}

namespace {

/// norm_optimal, gradient, inverse, pd (ilc/families.hpp).
std::unique_ptr<ilc::LearningAlgorithm> make_family(const AxisSpec& a, Eigen::Index n) {
  const bool dense = a.backend == ilc::Backend::dense;
  ilc::SignalOperatorPtr Q;
  if (a.q_filter) {
    const ilc::TransferFunction H = ilc::butterworth(a.q_filter->order, a.q_filter->cutoff);
    Q = dense ? ilc::matrix_operator(ilc::zero_phase_matrix(H, n)) : ilc::zero_phase_filter(H, n);
  }
  switch (a.algorithm) {
    case AlgorithmKind::norm_optimal: {
      if (a.constraints) {
        ilc::NormOptimalWeights w;
        w.error_weight = a.error_weight;
        w.input_weight = a.input_weight;
        w.change_weight = a.change_weight;
        if (a.weight_filter)
          w.weight_filter = ilc::butterworth(a.weight_filter->order, a.weight_filter->cutoff);
        return std::make_unique<ilc::ConstrainedNormOptimalIlc>(
            ilc::TransferFunction(a.num, a.den), n, w, *a.constraints, a.backend, qp_options(a, n));
      }
      ilc::NormOptimalOptions o;
      o.error_weight = a.error_weight;
      o.input_weight = a.input_weight;
      o.change_weight = a.change_weight;
      if (a.weight_filter)
        o.weight_filter = ilc::butterworth(a.weight_filter->order, a.weight_filter->cutoff);
      return std::make_unique<ilc::NormOptimalIlc>(ilc::TransferFunction(a.num, a.den), o, n,
                                                   a.backend);
    }
    case AlgorithmKind::gradient: {
      ilc::GradientOptions o;
      o.rule = a.step ? ilc::StepRule::fixed : ilc::StepRule::steepest;
      o.beta = a.step.value_or(1.0);
      return std::make_unique<ilc::GradientIlc>(
          ilc::make_model_operator(ilc::TransferFunction(a.num, a.den), n, a.backend), o, Q);
    }
    case AlgorithmKind::inverse:
      return std::make_unique<ilc::InverseIlc>(
          ilc::make_stable_inverse(ilc::TransferFunction(a.num, a.den), n, a.backend), a.gain, Q);
    case AlgorithmKind::pd:
      return std::make_unique<ilc::PdIlc>(ilc::PdOptions{a.kp, a.kd, a.shift}, n, a.backend, Q);
    case AlgorithmKind::model_free:
      return std::make_unique<ilc::ModelFreeIlc>(n, ilc::ModelFreeOptions{a.alpha, a.mf_step});
    default:
      break;
  }
  throw ilc::InvalidArgument("algorithm " + std::string(to_string(a.algorithm)) +
                             " is not one of the families");
}

}  // namespace

namespace {

/// The gain rule of a Kalman-family algorithm (adaptive, fixed_gain, kalman).
ilc::GainRule gain_rule(AlgorithmKind kind) {
  return kind == AlgorithmKind::adaptive     ? ilc::GainRule::adaptive
         : kind == AlgorithmKind::fixed_gain ? ilc::GainRule::fixed
                                             : ilc::GainRule::kalman;
}

}  // namespace

std::unique_ptr<ilc::LearningAlgorithm> make_algorithm(const Job& job, const AxisSpec& a) {
  const Eigen::Index n = job.samples;
  try {
    if (a.algorithm == AlgorithmKind::traditional) {
      ilc::SignalOperatorPtr Q =
          a.q_filter
              ? ilc::zero_phase_filter(ilc::butterworth(a.q_filter->order, a.q_filter->cutoff), n)
              : ilc::shifted_filter(1.0, 0, n);
      ilc::SignalOperatorPtr L = ilc::shifted_filter(a.l_gain, a.l_shift, n);
      return std::make_unique<ilc::TraditionalIlc>(std::move(Q), std::move(L));
    }
    if (a.backend == ilc::Backend::dense && n > max_dense_samples)
      throw InputError(job.source + ":" + std::to_string(a.line) + ": " + a.label +
                       ": backend dense at " + std::to_string(n) + " samples, expected at most " +
                       std::to_string(max_dense_samples) +
                       " (its O(n^3) design of n x n matrices would be redone on every update); "
                       "use backend: structured (or auto), the O(n) backend of the same learning");
    if (!is_kalman(a.algorithm)) return make_family(a, n);
    ilc::TransferFunction G(a.num, a.den);
    ilc::LqWeights w;
    w.zeta = a.zeta;
    if (a.weight_filter) w.H = ilc::butterworth(a.weight_filter->order, a.weight_filter->cutoff);
    w.delta_g = a.delta_g;
    ilc::KalmanOptions o;
    o.rule = gain_rule(a.algorithm);
    o.p0 = a.p0;
    o.r_n = a.r_n;
    o.r_delta_d = a.r_delta_d;
    o.kappa = a.kappa;
    o.validate();
    if (a.constraints)
      return std::make_unique<ilc::ConstrainedKalmanIlc>(G, w, n, o, *a.constraints, a.backend,
                                                         qp_options(a, n));
    return std::make_unique<ilc::KalmanIlc>(ilc::make_lq(G, w, n, a.backend), o);
  } catch (const ilc::InvalidArgument& e) {
    throw InputError(job.source + ":" + std::to_string(a.line) + ": " + a.label + ": " + e.what());
  } catch (const std::bad_alloc&) {
    throw Failure(job.source + ":" + std::to_string(a.line) + ": " + a.label +
                  ": out of memory building the design for " + std::to_string(n) + " samples" +
                  (a.backend == ilc::Backend::dense
                       ? " (backend dense forms n x n matrices; use backend: auto)"
                       : ""));
  }
}

std::unique_ptr<ilc::LearningAlgorithm> make_group_algorithm(const Job& job,
                                                             const GroupSpec& group) {
  const Eigen::Index n = job.samples;
  const int m = static_cast<int>(group.axes.size());
  const AxisSpec& a = group.design;
  const std::string where = job.source + ":" + std::to_string(group.line) + ": " + group.label;
  try {
    if (!group.model) throw ilc::InvalidArgument("the group has no model");
    const ilc::TransferMatrix& G = *group.model;
    if (a.backend == ilc::Backend::dense && m * n > max_dense_samples)
      throw InputError(where + ": backend dense at " + std::to_string(m) + " axes x " +
                       std::to_string(n) + " samples = " + std::to_string(m * n) +
                       " stacked samples, expected at most " + std::to_string(max_dense_samples) +
                       " (its O((m n)^3) design of m n x m n matrices would be redone on every "
                       "update); use backend: structured (or auto), the O(n) backend of the same "
                       "learning");
    const bool dense = a.backend == ilc::Backend::dense;
    if (is_kalman(a.algorithm)) {
      ilc::MimoLqWeights w;
      w.zeta = a.zeta;
      if (a.weight_filter)
        w.H = {ilc::butterworth(a.weight_filter->order, a.weight_filter->cutoff)};
      w.delta_g = a.delta_g;
      ilc::MimoKalmanOptions o;
      o.rule = gain_rule(a.algorithm);
      o.gain = group.gain_structure;
      o.p0 = a.p0;
      o.r_n = group.r_n;
      o.r_delta_d = a.r_delta_d;
      o.kappa = a.kappa;
      return std::make_unique<ilc::MimoKalmanIlc>(ilc::make_mimo_lq(G, w, n, a.backend), o);
    }
    switch (a.algorithm) {
      case AlgorithmKind::norm_optimal: {
        ilc::NormOptimalOptions o;
        o.error_weight = a.error_weight;
        o.input_weight = a.input_weight;
        o.change_weight = a.change_weight;
        if (a.weight_filter)
          o.weight_filter = ilc::butterworth(a.weight_filter->order, a.weight_filter->cutoff);
        return std::make_unique<ilc::NormOptimalIlc>(ilc::make_norm_optimal(G, o, n, a.backend));
      }
      case AlgorithmKind::gradient:
      case AlgorithmKind::inverse: {
        ilc::SignalOperatorPtr Q;
        if (a.q_filter) {
          const ilc::TransferFunction H = ilc::butterworth(a.q_filter->order, a.q_filter->cutoff);
          Q = ilc::channelwise(dense ? ilc::matrix_operator(ilc::zero_phase_matrix(H, n))
                                     : ilc::zero_phase_filter(H, n),
                               m);
        }
        // The group inverse G^+ = P (I x N^+) of mimo_algorithms.hpp (det G = N / D).
        if (a.algorithm == AlgorithmKind::inverse)
          return std::make_unique<ilc::InverseIlc>(ilc::make_stable_inverse(G, n, a.backend),
                                                   a.gain, std::move(Q));
        ilc::GradientOptions o;
        o.rule = a.step ? ilc::StepRule::fixed : ilc::StepRule::steepest;
        o.beta = a.step.value_or(1.0);
        return std::make_unique<ilc::GradientIlc>(ilc::make_model_operator(G, n, a.backend), o,
                                                  std::move(Q));
      }
      default:
        break;
    }
    throw ilc::InvalidArgument("algorithm " + std::string(to_string(a.algorithm)) +
                               " is not available for a group");
  } catch (const ilc::InvalidArgument& e) {
    throw InputError(where + ": " + e.what());
  } catch (const std::bad_alloc&) {
    throw Failure(where + ": out of memory building the design for " + std::to_string(m) +
                  " axes of " + std::to_string(n) + " samples" +
                  (a.backend == ilc::Backend::dense
                       ? " (backend dense forms m n x m n matrices; use backend: auto)"
                       : ""));
  }
}

}  // namespace ilc::app
