#include "workflow.hpp"

#include <spawn.h>
#include <sys/wait.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <ilc/analysis.hpp>
#include <ilc/butterworth.hpp>
#include <ilc/design.hpp>
#include <ilc/excitation.hpp>
#include <ilc/identification.hpp>
#include <ilc/mimo_analysis.hpp>
#include <ilc/mimo_identification.hpp>
#include <ilc/noise.hpp>
#include <memory>
#include <numbers>
#include <ostream>
#include <set>
#include <sstream>

#include "csv.hpp"
#include "errors.hpp"
#include "files.hpp"
#include "job.hpp"
#include "matfile.hpp"
#include "npy.hpp"
#include "numbers.hpp"
#include "store.hpp"

extern char** environ;

namespace ilc::app {
namespace {

namespace fs = std::filesystem;
using Eigen::VectorXd;

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return std::string(s.substr(b, e - b + 1));
}

std::vector<std::string> split(std::string_view s, char sep) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const auto pos = s.find(sep, start);
    out.push_back(trim(s.substr(start, pos == std::string_view::npos ? pos : pos - start)));
    if (pos == std::string_view::npos) return out;
    start = pos + 1;
  }
}

std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

/// A signal file whose axes are the columns of its header (a leading time column aside), and
/// whose length is its number of data rows. parse_signals checks everything else.
struct SignalFile {
  std::vector<std::string> axes;
  std::vector<VectorXd> columns;
};

SignalFile read_any_signals(const fs::path& path, std::optional<Eigen::Index> samples = {}) {
  if (const SignalFormat format = signal_format(path); format != SignalFormat::csv) {
    NamedSignals named;
    if (format == SignalFormat::npy) {
      const MappedFile file(path, default_max_file_bytes, "an .npy file of at most 64 MiB");
      named = parse_npy_named(file.text(), path.string());
    } else {
      named = read_mat_named(path);
    }
    const Eigen::Index n = named.columns.front().size();
    if (samples && n != *samples)
      throw InputError(escape_for_message(path.string()) + ": " + std::to_string(n) +
                       " samples, expected " + std::to_string(*samples) +
                       " (the samples of the first file)");
    return SignalFile{std::move(named.axes), std::move(named.columns)};
  }
  const std::string text = read_file(path);
  SignalFile f;
  const auto eol = text.find('\n');
  for (std::string& name : split(std::string_view(text).substr(0, eol), ','))
    if (!(f.axes.empty() && name == "time")) f.axes.push_back(name);
  Eigen::Index rows = 0;
  if (eol != std::string::npos) {
    std::istringstream in(text.substr(eol + 1));
    for (std::string line; std::getline(in, line);) rows += !trim(line).empty();
  }
  try {
    f.columns = parse_signals(text, path.string(), f.axes, samples.value_or(rows));
  } catch (const InputError& e) {
    // The length comes from the first file here, not from a job.
    std::string m = e.what();
    if (const auto pos = m.find(" (samples in the job)"); pos != std::string::npos)
      m.replace(pos, 21, samples ? " (the rows of the first file)" : "");
    throw InputError(m);
  }
  return f;
}

std::string number_list(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + format_number(v[i]);
  return s + "]";
}

std::string json_list(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + json_number(v[i]);
  return s + "]";
}

std::string json_list(const VectorXd& v) {
  return json_list(std::vector<double>(v.data(), v.data() + v.size()));
}

/// The model's coefficients in powers of q^-1 with the delay's leading zeros (the job file's form).
std::string model_text(const ilc::TransferFunction& G) {
  return "{num: " + number_list(G.num()) + ", den: " + number_list(G.den()) + "}";
}

std::string complex_text(std::complex<double> z) {
  if (z.imag() == 0.0) return format_number(z.real());
  std::ostringstream os;
  os.precision(6);
  os << z.real() << (z.imag() < 0 ? "-" : "+") << std::abs(z.imag()) << "i";
  return os.str();
}

std::string short_number(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

void require_option(bool ok, const std::string& option, const std::string& value,
                    const std::string& expected) {
  if (!ok) throw InputError(option + " " + value + ": out of range, expected " + expected);
}

// ---------------------------------------------------------------------------------------------
// Running the plotting script.

std::string plot_python() {
  if (const char* p = std::getenv("ILC_PYTHON"); p && *p) return p;
#ifdef ILC_PLOT_PYTHON
  return ILC_PLOT_PYTHON;
#else
  return {};
#endif
}

/// The plotting script: $ILC_PLOT_SCRIPT; else the installed copy next to an installed ilc
/// (<prefix>/bin/ilc runs <prefix>/share/ilc/plot_learning.py, placed by `cmake --install`);
/// else the source tree's, for the ilc of a build tree.
std::string plot_script() {
  if (const char* p = std::getenv("ILC_PLOT_SCRIPT"); p && *p) return p;
#ifdef ILC_PLOT_SCRIPT_INSTALLED
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = self.parent_path().parent_path() / ILC_PLOT_SCRIPT_INSTALLED;
    if (fs::is_regular_file(installed, ec)) return installed.string();
  }
#endif
#ifdef ILC_PLOT_SCRIPT
  return ILC_PLOT_SCRIPT;
#else
  return {};
#endif
}

/// Runs `python plot_learning.py KIND DATA OUTDIR`; throws Failure when it does not succeed.
void run_plot_script(const std::string& kind, const fs::path& data, const fs::path& dir) {
  const std::string python = plot_python(), script = plot_script();
  if (python.empty())
    throw Failure(
        "plot: no Python interpreter with matplotlib and numpy was found when ilc was built; "
        "set ILC_PYTHON");
  std::vector<std::string> args = {python, script, kind, data.string(), dir.string()};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (::posix_spawnp(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ) != 0)
    throw Failure("plot: cannot run " + python + " (set ILC_PYTHON to a python3 with matplotlib)");
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw Failure("plot: " + python + " " + script + " " + kind + " failed (exit status " +
                  std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")");
}

void make_directory(const fs::path& dir, const std::string& option) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw InputError(option + " " + dir.string() + ": cannot create the directory (" +
                     ec.message() + ")");
}

// ---------------------------------------------------------------------------------------------
// ilc excite

struct ExciteOptions {
  long samples = 0;
  double amplitude = 0.0;
  std::string kind;
  double band = 1.0;
  std::uint64_t seed = 1;
  std::string axes;
  bool group = false;  ///< the axes are one group: uncorrelated columns (excitation_group)
  fs::path out;
  std::optional<double> sample_time;
};

/// The sample counts nearest to o.samples, one at or below it and one above, over which a prbs
/// group holds whole periods: n with n mod excitation_group_period(n) = 0. The period L h depends
/// on n (L the longest m-sequence with L h <= n), so the one above is searched (at most one
/// period of calls, each O(31)).
std::pair<long, long> whole_prbs_periods(ilc::ExcitationOptions o, int channels) {
  const long n = static_cast<long>(o.samples);
  const long period = static_cast<long>(ilc::excitation_group_period(o, channels));
  // Below n the same L still fits (period <= (n / period) period <= n < 2 L h + h).
  const long below = n / period * period;
  for (long t = n + 1;; ++t) {
    o.samples = t;
    if (t % static_cast<long>(ilc::excitation_group_period(o, channels)) == 0) return {below, t};
  }
}

int run_excite(const ExciteOptions& o, std::ostream& out) {
  require_option(o.samples >= 2, "--samples", std::to_string(o.samples), "an integer >= 2");
  require_option(std::isfinite(o.amplitude) && o.amplitude > 0, "--amplitude",
                 format_number(o.amplitude), "a bound > 0 on |u|");
  require_option(std::isfinite(o.band) && o.band > 0 && o.band <= 1, "--band",
                 format_number(o.band), "a fraction of Nyquist in (0, 1]");
  if (o.sample_time)
    require_option(std::isfinite(*o.sample_time) && *o.sample_time > 0, "--sample-time",
                   format_number(*o.sample_time), "seconds > 0");
  const std::vector<std::string> axes = split(o.axes, ',');
  std::set<std::string> seen;
  for (const auto& a : axes) {
    if (a.empty())
      throw InputError("--axes '" + o.axes +
                       "': empty axis name, expected names separated by commas");
    if (!seen.insert(a).second)
      throw InputError("--axes '" + o.axes + "': axis '" + a + "' given twice");
  }
  ilc::ExcitationOptions e;
  e.samples = o.samples;
  e.amplitude = o.amplitude;
  e.kind = o.kind == "prbs"    ? ilc::ExcitationKind::prbs
           : o.kind == "steps" ? ilc::ExcitationKind::steps
                               : ilc::ExcitationKind::multisine;
  e.band = o.band;
  e.seed = o.seed;
  std::vector<VectorXd> columns;
  std::string uncorrelated;
  if (o.group) {
    const int m = static_cast<int>(axes.size());
    if (m < 2)
      throw InputError("--group: --axes '" + o.axes +
                       "' names 1 axis, expected at least 2 (the axes of the group)");
    const Eigen::Index period =
        library_call("excite --group", [&] { return ilc::excitation_group_period(e, m); });
    if (e.kind == ilc::ExcitationKind::prbs && o.samples % period != 0) {
      const auto [below, above] = whole_prbs_periods(e, m);
      throw InputError("--samples " + std::to_string(o.samples) +
                       ": not a whole number of the group's prbs periods (" +
                       std::to_string(period) + " samples), expected a multiple such as " +
                       std::to_string(below) + " or " + std::to_string(above));
    }
    const ilc::Matrix u =
        library_call("excite --group", [&] { return ilc::excitation_group(e, m); });
    for (int j = 0; j < m; ++j) columns.push_back(u.col(j));
    uncorrelated =
        e.kind == ilc::ExcitationKind::prbs
            ? "; one group: shifted m-sequences, period " + std::to_string(period) + " samples"
        : e.kind == ilc::ExcitationKind::multisine
            ? "; one group: disjoint DFT bins, cross-correlation 0 at every lag"
            : "; one group: orthogonal levels, cross-correlation 0 at lag 0";
  } else {
    for (std::size_t i = 0; i < axes.size(); ++i)
      columns.push_back(
          library_call("excite", [&] { return ilc::excitation(e, static_cast<int>(i)); }));
  }
  write_signals(o.out, axes, columns, o.sample_time);
  out << "wrote " << o.out.string() << ": " << o.kind << ", " << o.samples
      << " samples, |u| <= " << format_number(o.amplitude) << ", band " << format_number(o.band)
      << " of Nyquist, axes " << join(axes) << uncorrelated << "\n";
  return exit_ok;
}

// ---------------------------------------------------------------------------------------------
// ilc identify

struct IdentifyOptions {
  fs::path input, output;
  std::string order;
  int delay = 1;
  std::optional<std::string> axis;
  std::optional<std::string> group;  ///< A,B[,C]: one MIMO ARX model of these axes
  std::optional<std::string> name;   ///< the group's name in the `groups:` entry (default group)
  bool json = false;
  double band = 1.0;
  int error_order = 0;  ///< 0: min(30, N / 4)
};

std::size_t column_index(const SignalFile& f, const std::string& a, const fs::path& p) {
  const auto it = std::find(f.axes.begin(), f.axes.end(), a);
  if (it == f.axes.end())
    throw InputError(p.string() + ": no column '" + a + "', expected one of " + join(f.axes));
  return static_cast<std::size_t>(it - f.axes.begin());
}

/// The names of a comma-separated option: none empty, none twice.
std::vector<std::string> axis_list(const std::string& option, const std::string& value) {
  const std::vector<std::string> axes = split(value, ',');
  std::set<std::string> seen;
  for (const auto& a : axes) {
    if (a.empty())
      throw InputError(option + " '" + value +
                       "': empty axis name, expected names separated by commas");
    if (!seen.insert(a).second)
      throw InputError(option + " '" + value + "': axis '" + a + "' given twice");
  }
  return axes;
}

/// `ilc identify --group A,B`: one MIMO ARX model of the group's axes (each output on all
/// inputs, ilc::identify_mimo_arx with the same orders for every pair), its fit per output, and
/// the `groups:` entry of the job file (numbers in shortest round-trip form: the job's model is
/// the identified one bit for bit).
int run_identify_group(const IdentifyOptions& o, const ilc::ArxOrders& orders, const SignalFile& u,
                       const SignalFile& y, std::ostream& out) {
  const std::vector<std::string> axes = axis_list("--group", *o.group);
  if (axes.size() < 2)
    throw InputError("--group '" + *o.group +
                     "': 1 axis, expected at least 2 axes separated by commas");
  const std::string name = o.name.value_or("group");
  if (name.empty() || name.find_first_of(" \t,:[]{}#&*!|>%@`\"'") != std::string::npos)
    throw InputError("--name '" + name +
                     "': not a plain name, expected letters, digits, '_' or '-' (no spaces or "
                     "YAML punctuation)");
  const int m = static_cast<int>(axes.size());
  std::vector<std::size_t> iu, iy;
  for (const auto& a : axes) {
    iu.push_back(column_index(u, a, o.input));
    iy.push_back(column_index(y, a, o.output));
  }
  const Eigen::Index n = u.columns[iu[0]].size();
  ilc::Matrix U(n, m), Y(n, m);
  for (int j = 0; j < m; ++j) {
    U.col(j) = u.columns[iu[j]];
    Y.col(j) = y.columns[iy[j]];
  }
  const ilc::MimoArxResult r = library_call(
      o.input.string() + ", " + o.output.string() + ": group " + name + " (" + join(axes) + ")",
      [&] { return ilc::identify_mimo_arx(U, Y, ilc::MimoArxOrders::uniform(orders)); });
  const auto entry = [&](int i, int j, bool json) {
    const ilc::TransferFunction& G = r.model(i, j);
    return json ? "{\"num\": " + json_list(G.num()) + ", \"den\": " + json_list(G.den()) + "}"
                : model_text(G);
  };
  if (o.json) {
    std::string transfer = "[";
    for (int i = 0; i < m; ++i) {
      transfer += std::string(i ? ", " : "") + "[";
      for (int j = 0; j < m; ++j) transfer += std::string(j ? ", " : "") + entry(i, j, true);
      transfer += "]";
    }
    std::string names = "[";
    for (int i = 0; i < m; ++i) names += std::string(i ? ", " : "") + json_string(axes[i]);
    out << "{\"group\": " << json_string(name) << ", \"axes\": " << names << "]"
        << ", \"transfer\": " << transfer << "]"
        << ", \"fit_percent\": " << json_list(r.fit_percent)
        << ", \"prediction_fit_percent\": " << json_list(r.prediction_fit_percent)
        << ", \"residual_variance\": " << json_list(r.residual_variance) << "}\n";
    return exit_ok;
  }
  out << "group " << name << " (" << join(axes) << "): MIMO ARX, each output on all inputs, na "
      << orders.na << ", nb " << orders.nb << ", nk " << orders.nk << "\n";
  for (int i = 0; i < m; ++i)
    out << "  " << axes[i] << ": fit_percent " << short_number(r.fit_percent[i])
        << ", prediction_fit_percent " << short_number(r.prediction_fit_percent[i])
        << ", residual_variance " << format_number(r.residual_variance[i]) << "\n";
  out << "# the job file's entry (rows: outputs, columns: inputs, in the order of axes):\n";
  out << "groups:\n  - name: " << name << "\n    axes: [" << join(axes) << "]\n";
  out << "    model:\n      transfer:\n";
  for (int i = 0; i < m; ++i) {
    out << "        - [";
    for (int j = 0; j < m; ++j) out << (j ? ", " : "") << entry(i, j, false);
    out << "]\n";
  }
  return exit_ok;
}

int run_identify(const IdentifyOptions& o, std::ostream& out) {
  const std::vector<std::string> parts = split(o.order, ',');
  auto order_value = [&](const std::string& s, const char* what, long low) {
    const auto v = parse_integer(s);
    if (parts.size() != 2 || !v || *v < low || *v > 100)
      throw InputError("--order '" + o.order + "': " + what + " '" + s +
                       "' is not valid, expected NA,NB with NA in 0..100 and NB in 1..100");
    return static_cast<int>(*v);
  };
  if (parts.size() != 2)
    throw InputError("--order '" + o.order + "': expected NA,NB (two integers)");
  ilc::ArxOrders orders{order_value(parts[0], "NA", 0), order_value(parts[1], "NB", 1), o.delay};
  require_option(o.delay >= 0 && o.delay <= 100, "--delay", std::to_string(o.delay),
                 "an integer in 0..100");
  require_option(std::isfinite(o.band) && o.band > 0 && o.band <= 1, "--band",
                 format_number(o.band), "a fraction of Nyquist in (0, 1]");
  require_option(o.error_order >= 0 && o.error_order <= 1000, "--error-order",
                 std::to_string(o.error_order), "an integer in 1..1000 (0: automatic)");
  if (o.group && o.axis)
    throw InputError("--group '" + *o.group + "' and --axis '" + *o.axis +
                     "': give one, expected --axis for one SISO model or --group for a MIMO one");
  const SignalFile u = read_any_signals(o.input);
  const SignalFile y = read_any_signals(o.output, u.columns.empty() ? 0 : u.columns[0].size());
  if (o.group) return run_identify_group(o, orders, u, y, out);
  if (o.name)
    throw InputError("--name '" + *o.name + "': names a group, expected it with --group A,B");
  std::vector<std::string> axes = o.axis ? std::vector<std::string>{*o.axis} : u.axes;
  auto index_in = [&](const SignalFile& f, const std::string& a, const fs::path& p) {
    return column_index(f, a, p);
  };
  std::string json = "[";
  for (std::size_t i = 0; i < axes.size(); ++i) {
    const std::string& a = axes[i];
    const VectorXd& ua = u.columns[index_in(u, a, o.input)];
    const VectorXd& ya = y.columns[index_in(y, a, o.output)];
    const std::string context = o.input.string() + ", " + o.output.string() + ": axis " + a;
    const ilc::ArxResult r =
        library_call(context, [&] { return ilc::identify_arx(ua, ya, orders); });
    if (o.json) {
      json += std::string(i ? ", " : "") + "{\"axis\": " + json_string(a) +
              ", \"num\": " + json_list(r.model.num()) + ", \"den\": " + json_list(r.model.den()) +
              ", \"fit_percent\": " + json_number(r.fit_percent) +
              ", \"residual_variance\": " + json_number(r.residual_variance) + "}";
      continue;
    }
    out << a << ":\n";
    out << "  model: " << model_text(r.model) << "\n";
    out << "  fit_percent: " << short_number(r.fit_percent)
        << "            # NRMSE fit of the simulated output from rest (compare, horizon inf)\n";
    out << "  prediction_fit_percent: " << short_number(r.prediction_fit_percent)
        << "  # one step ahead\n";
    out << "  residual_variance: " << format_number(r.residual_variance) << "\n";
    const long N = static_cast<long>(ua.size());
    const int m = o.error_order ? o.error_order : static_cast<int>(std::min<long>(30, N / 4));
    if (m < 1 || N < 2 * m) {
      out << "  model_error: not estimated (" << N << " samples, a FIR of order " << m << " needs "
          << 2 * m << ")\n";
      continue;
    }
    const ilc::ModelErrorModel e = library_call(context, [&] {
      return ilc::model_error_model(r.model, ua, ya, {m, 2.0});
    });
    const ilc::ModelErrorBound b = ilc::relative_error_bound(e, r.model);
    const double with = ilc::max_in_band(b, o.band, true),
                 without = ilc::max_in_band(b, o.band, false);
    out << "  model_error: " << short_number(with)
        << "  # max |G0 - G|/|G| for w <= " << format_number(o.band)
        << " of Nyquist, 2 sd margin (estimate " << short_number(without) << "; FIR order " << m
        << ")\n";
    std::vector<double> scaled = r.model.num();
    for (double& c : scaled) c *= 1.0 + with;
    std::string num = join(
        [&] {
          std::vector<std::string> s;
          for (double c : scaled) s.push_back(format_number(c));
          return s;
        }(),
        ",");
    std::vector<std::string> den;
    for (double c : r.model.den()) den.push_back(format_number(c));
    out << "  check_plant: " << a << "=" << num << "/" << join(den, ",")
        << "  # the model scaled by 1 + model_error\n";
  }
  if (o.json) out << json << "]\n";
  return exit_ok;
}

// ---------------------------------------------------------------------------------------------
// ilc noise

struct NoiseOptions {
  std::vector<fs::path> measured;
  bool json = false;
};

int run_noise(const NoiseOptions& o, std::ostream& out) {
  if (o.measured.size() < 2)
    throw InputError("--measured: " + std::to_string(o.measured.size()) +
                     " file given, expected at least 2 trials run with the same input");
  const SignalFile first = read_any_signals(o.measured[0]);
  std::vector<std::vector<VectorXd>> trials{first.columns};
  for (std::size_t i = 1; i < o.measured.size(); ++i)
    trials.push_back(read_any_signals(o.measured[i], first.columns[0].size()).columns);
  std::string json = "[";
  if (!o.json) out << "axis  r_n  degrees  relative_std\n";
  for (std::size_t a = 0; a < first.axes.size(); ++a) {
    std::vector<ilc::Vector> y;
    for (const auto& t : trials) y.push_back(t[a]);
    const ilc::NoiseEstimate e = library_call("noise: axis " + first.axes[a],
                                              [&] { return ilc::estimate_noise_variance(y); });
    if (o.json)
      json += std::string(a ? ", " : "") + "{\"axis\": " + json_string(first.axes[a]) +
              ", \"r_n\": " + json_number(e.r_n) + ", \"degrees\": " + std::to_string(e.degrees) +
              ", \"relative_std\": " + json_number(e.relative_std) + "}";
    else
      out << first.axes[a] << "  " << format_number(e.r_n) << "  " << e.degrees << "  "
          << short_number(e.relative_std) << "\n";
  }
  if (o.json) out << json << "]\n";
  return exit_ok;
}

// ---------------------------------------------------------------------------------------------
// ilc check and ilc design JOB.yaml

struct Plant {
  std::string axis, text;
  ilc::TransferFunction P;
};

std::vector<double> coefficient_list(const std::string& s, const std::string& spec,
                                     const char* what) {
  std::vector<double> c;
  for (const std::string& t : split(s, ',')) {
    const auto v = parse_number(t);
    if (!v || !std::isfinite(*v))
      throw InputError(
          "--plant '" + spec + "': " + what + " coefficient '" + t +
          "' is not a finite number, expected comma-separated numbers in powers of q^-1");
    c.push_back(*v);
  }
  return c;
}

Plant parse_plant(const std::string& spec, const Job& job) {
  const auto eq = spec.find('='), slash = spec.find('/');
  if (eq == std::string::npos || slash == std::string::npos || slash < eq)
    throw InputError("--plant '" + spec +
                     "': expected AXIS=NUM/DEN, e.g. joint1=0,0.06,0.04/1,-0.9");
  Plant p{trim(spec.substr(0, eq)), spec.substr(eq + 1), ilc::TransferFunction::gain(1.0)};
  const auto names = job.axis_names();
  if (std::find(names.begin(), names.end(), p.axis) == names.end())
    throw InputError("--plant '" + spec + "': unknown axis '" + p.axis +
                     "', expected one of the job's axes (" + join(names) + ")");
  const auto num = coefficient_list(spec.substr(eq + 1, slash - eq - 1), spec, "numerator");
  const auto den = coefficient_list(spec.substr(slash + 1), spec, "denominator");
  if (den[0] == 0.0)
    throw InputError("--plant '" + spec + "': den[0] is 0, expected a nonzero leading coefficient");
  p.P = ilc::TransferFunction(num, den);
  return p;
}

std::string where(const Job& job, const AxisSpec& a, const std::string& key) {
  const auto it = a.key_lines.find(key);
  return job.source + ":" + std::to_string(it != a.key_lines.end() ? it->second : a.line) + ": " +
         a.label;
}

/// kappa range of a Kalman-family axis: [kappa_inf, 1] (adaptive, kalman), the fixed kappa.
std::pair<double, double> kappa_range(const AxisSpec& a) {
  if (a.algorithm == AlgorithmKind::fixed_gain) return {a.kappa, a.kappa};
  return {ilc::kappa_infinity(a.r_n, a.r_delta_d), 1.0};
}

void print_model_summary(const ilc::TransferFunction& G, std::ostream& out) {
  const ilc::ModelSummary s = ilc::summarize_model(G);
  std::vector<std::string> poles;
  for (auto p : s.poles)
    poles.push_back(complex_text(p) + " (|" + short_number(std::abs(p)) + "|)");
  out << "  model: " << model_text(G) << "\n";
  out << "  poles: " << (poles.empty() ? std::string("none") : join(poles))
      << (s.stable ? ", stable" : ", NOT stable") << "\n";
  out << "  delay: " << s.delay << " samples; static gain: " << short_number(s.static_gain) << "\n";
}

/// p_inf, kappa_inf, the kappa range and the data-free sequence of a Kalman-family axis.
void print_kalman_summary(const Job& job, const AxisSpec& a, std::ostream& out) {
  const auto [kmin, kmax] = kappa_range(a);
  if (a.r_delta_d > 0) {
    out << "  p_inf: " << format_number(ilc::p_infinity(a.r_n, a.r_delta_d))
        << "; kappa_inf: " << format_number(ilc::kappa_infinity(a.r_n, a.r_delta_d)) << "\n";
  } else {
    out << "  p_inf: 0; kappa_inf: 0 (r_delta_d = 0: the filter stops learning)\n";
  }
  out << "  kappa range: [" << short_number(kmin) << ", " << short_number(kmax) << "]\n";
  if (a.algorithm != AlgorithmKind::fixed_gain) {
    std::vector<std::string> seq;
    for (long k = 0; k < 10; ++k) {
      const double p = ilc::p_after(k, a.p0, a.r_n, a.r_delta_d);
      seq.push_back(short_number(ilc::kappa_of(p, a.r_n)));
    }
    out << "  data-free kappa_k, k = 0..9: " << join(seq) << "\n";
  }
  out << "  noise floor |z|_2 = sqrt(n r_n): "
      << short_number(std::sqrt(static_cast<double>(job.samples) * a.r_n)) << "\n";
}

struct CheckOptions {
  fs::path job;
  std::vector<std::string> plants;
  bool json = false;
  std::optional<fs::path> plot;
  std::string method = "auto";
  std::optional<double> band;
};

/// One line with the law's parameters (docs/algorithms.md).
std::string family_summary(const AxisSpec& a) {
  std::string filter = "none";
  if (a.weight_filter)
    filter = "Butterworth order " + std::to_string(a.weight_filter->order) + ", cutoff " +
             format_number(a.weight_filter->cutoff);
  switch (a.algorithm) {
    case AlgorithmKind::norm_optimal:
      return "error_weight " + format_number(a.error_weight) + ", input_weight " +
             format_number(a.input_weight) + ", change_weight " + format_number(a.change_weight) +
             "; weight_filter: " + filter;
    case AlgorithmKind::gradient:
      return a.step ? "step " + format_number(*a.step)
                    : std::string("step steepest (analysed at its smallest step 1/|G|^2)");
    case AlgorithmKind::inverse:
      return "gain " + format_number(a.gain) +
             "; stable inverse: delay as an advance, zeros outside the unit circle by non-causal "
             "inversion";
    case AlgorithmKind::pd:
      return "kp " + format_number(a.kp) + ", kd " + format_number(a.kd) + ", shift " +
             std::to_string(a.shift);
    case AlgorithmKind::model_free:
      return "alpha " + format_number(a.alpha) + ", step " + format_number(a.mf_step) +
             "; no model needed: G^T e_k is measured by the adjoint trial (input u_k + alpha "
             "rev(e_k))";
    default:
      return {};
  }
}

/// The lifted G^T G's largest eigenvalue by power iteration on the filters: |G|_2^2 over n.
double model_norm_squared(const ilc::TransferFunction& G, Eigen::Index n) {
  ilc::Vector x = ilc::Vector::Ones(n) / std::sqrt(static_cast<double>(n));
  double lambda = 0.0;
  for (int it = 0; it < 200; ++it) {
    ilc::Vector y = G.filter_adjoint(G.filter(x));
    const double next = y.norm();
    if (next == 0.0) return 0.0;
    x = y / next;
    if (std::abs(next - lambda) <= 1e-12 * next) return next;
    lambda = next;
  }
  return lambda;
}

ilc::TrialMap trial_map(const AxisSpec& a, Eigen::Index n) {
  std::optional<ilc::TransferFunction> Hq;
  if (a.q_filter) Hq = ilc::butterworth(a.q_filter->order, a.q_filter->cutoff);
  switch (a.algorithm) {
    case AlgorithmKind::norm_optimal: {
      ilc::NormOptimalMap m{ilc::TransferFunction(a.num, a.den), a.error_weight, a.input_weight,
                            a.change_weight, std::nullopt};
      if (a.weight_filter) m.H = ilc::butterworth(a.weight_filter->order, a.weight_filter->cutoff);
      return m;
    }
    case AlgorithmKind::gradient: {
      // Steepest descent: its beta_k >= 1 / |G|^2 is data-dependent; analysed at that lower end.
      const ilc::TransferFunction G(a.num, a.den);
      return ilc::GradientMap{G, a.step ? *a.step : 1.0 / model_norm_squared(G, n), Hq};
    }
    case AlgorithmKind::inverse:
      return ilc::InverseMap{ilc::TransferFunction(a.num, a.den), a.gain, Hq};
    case AlgorithmKind::pd:
      return ilc::PdMap{a.kp, a.kd, a.shift, Hq};
    case AlgorithmKind::model_free:
      // The gradient map with the true plant as its model (plant_map below); the job's optional
      // model stands in here.
      return ilc::GradientMap{
          a.num.empty() ? ilc::TransferFunction::gain(1.0) : ilc::TransferFunction(a.num, a.den),
          a.mf_step, std::nullopt};
    default:
      break;
  }
  if (a.algorithm == AlgorithmKind::traditional) {
    ilc::TraditionalMap t;
    if (a.q_filter) t.Hq = ilc::butterworth(a.q_filter->order, a.q_filter->cutoff);
    t.l_gain = a.l_gain;
    t.l_shift = a.l_shift;
    return t;
  }
  const auto [kmin, kmax] = kappa_range(a);
  ilc::KalmanMap k{ilc::TransferFunction(a.num, a.den), a.zeta, std::nullopt, kmin, kmax};
  if (a.weight_filter) k.H = ilc::butterworth(a.weight_filter->order, a.weight_filter->cutoff);
  return k;
}

// ---------------------------------------------------------------------------------------------
// The groups of coupled axes in ilc check and ilc design JOB.yaml (issue 15).

std::string where(const Job& job, const GroupSpec& g, const std::string& key) {
  const auto it = g.key_lines.find(key);
  return job.source + ":" + std::to_string(it != g.key_lines.end() ? it->second : g.line) + ": " +
         g.label;
}

/// The group axis `axis` belongs to (Job::group_of, looked up here so that the workflow needs
/// no more of the job than its fields).
std::optional<std::size_t> group_index(const Job& job, int axis) {
  for (std::size_t g = 0; g < job.groups.size(); ++g)
    if (std::find(job.groups[g].axes.begin(), job.groups[g].axes.end(), axis) !=
        job.groups[g].axes.end())
      return g;
  return std::nullopt;
}

std::vector<std::string> group_axis_names(const Job& job, const GroupSpec& g) {
  std::vector<std::string> names;
  for (int a : g.axes) names.push_back(job.axes[a].name);
  return names;
}

/// The kappa box of a Kalman-family group: [min_i kappa_inf^i, 1] over the outputs (adaptive,
/// kalman; with one r_n per output the ranges differ, and the box holds all of them), or the
/// fixed kappa.
std::pair<double, double> kappa_range(const GroupSpec& g) {
  if (g.design.algorithm == AlgorithmKind::fixed_gain) return {g.design.kappa, g.design.kappa};
  double kmin = 1.0;
  for (double r_n : g.r_n) kmin = std::min(kmin, ilc::kappa_infinity(r_n, g.design.r_delta_d));
  return {kmin, 1.0};
}

std::vector<ilc::TransferFunction> butterworth_list(const std::optional<FilterSpec>& f) {
  if (!f) return {};
  return {ilc::butterworth(f->order, f->cutoff)};
}

/// The lifted G^T G's largest eigenvalue of a group by power iteration on the filters.
double model_norm_squared(const ilc::TransferMatrix& G, Eigen::Index n) {
  const Eigen::Index size = static_cast<Eigen::Index>(G.inputs()) * n;
  ilc::Vector x = ilc::Vector::Ones(size) / std::sqrt(static_cast<double>(size));
  double lambda = 0.0;
  for (int it = 0; it < 200; ++it) {
    ilc::Vector y = G.filter_adjoint(G.filter(x, n), n);
    const double next = y.norm();
    if (next == 0.0) return 0.0;
    x = y / next;
    if (std::abs(next - lambda) <= 1e-12 * next) return next;
    lambda = next;
  }
  return lambda;
}

/// The group's trial-to-trial map (ilc/mimo_analysis.hpp); nullopt for an algorithm the library
/// has no group map of.
std::optional<ilc::MimoTrialMap> group_trial_map(const GroupSpec& g, Eigen::Index n) {
  const AxisSpec& d = g.design;
  const ilc::TransferMatrix& G = *g.model;
  switch (d.algorithm) {
    case AlgorithmKind::norm_optimal:
      return ilc::MimoNormOptimalMap{G, d.error_weight, d.input_weight, d.change_weight,
                                     butterworth_list(d.weight_filter)};
    case AlgorithmKind::gradient:
      // Steepest descent: analysed at its smallest step 1 / |G|^2, as for one axis.
      return ilc::MimoGradientMap{G, d.step ? *d.step : 1.0 / model_norm_squared(G, n),
                                  butterworth_list(d.q_filter)};
    default:
      break;
  }
  if (!is_kalman(d.algorithm)) return std::nullopt;
  const auto [kmin, kmax] = kappa_range(g);
  return ilc::MimoKalmanMap{G, ilc::MimoLqWeights{d.zeta, butterworth_list(d.weight_filter), 0.0},
                            kmin, kmax, g.gain_structure == ilc::GainStructure::per_output};
}

/// p_inf and kappa_inf per output of a Kalman-family group (the scalar recursion of
/// ilc/design.hpp per output, docs/mimo.md), or once for the scalar gain.
void print_group_kalman_summary(const Job& job, const GroupSpec& g,
                                const std::vector<std::string>& names, std::ostream& out) {
  const AxisSpec& d = g.design;
  auto line = [&](double r_n) {
    std::string s;
    if (d.algorithm == AlgorithmKind::fixed_gain) {
      s = "kappa " + short_number(d.kappa) + " (fixed)";
    } else if (d.r_delta_d > 0) {
      s = "p_inf " + format_number(ilc::p_infinity(r_n, d.r_delta_d)) + "; kappa_inf " +
          format_number(ilc::kappa_infinity(r_n, d.r_delta_d));
    } else {
      s = "p_inf 0; kappa_inf 0 (r_delta_d = 0: the filter stops learning)";
    }
    return s + "; r_n " + format_number(r_n) + "; noise floor |z|_2 = sqrt(n r_n): " +
           short_number(std::sqrt(static_cast<double>(job.samples) * r_n));
  };
  if (g.gain_structure == ilc::GainStructure::scalar) {
    out << "  gain scalar (one kappa_k for the group): " << line(g.r_n.front()) << "\n";
  } else {
    for (std::size_t i = 0; i < names.size(); ++i)
      out << "  output " << names[i] << ": " << line(g.r_n.size() == 1 ? g.r_n[0] : g.r_n[i])
          << "\n";
  }
  const auto [kmin, kmax] = kappa_range(g);
  out << "  kappa range: [" << short_number(kmin) << ", " << short_number(kmax) << "]"
      << (g.gain_structure == ilc::GainStructure::per_output ? " for each output" : "") << "\n";
}

void print_group_model(const GroupSpec& g, const std::vector<std::string>& names,
                       std::ostream& out) {
  const ilc::TransferMatrix& G = *g.model;
  out << "  model (rows: outputs, columns: inputs " << join(names) << "):\n";
  bool stable = true;
  double largest = 0.0;
  for (int i = 0; i < G.outputs(); ++i) {
    out << "    " << names[i] << ": [";
    for (int j = 0; j < G.inputs(); ++j) {
      out << (j ? ", " : "") << model_text(G(i, j));
      const ilc::ModelSummary s = ilc::summarize_model(G(i, j));
      stable = stable && s.stable;
      for (auto p : s.poles) largest = std::max(largest, std::abs(p));
    }
    out << "]\n";
  }
  out << "  poles: largest |" << short_number(largest) << "|"
      << (stable ? ", stable" : ", NOT stable") << (G.decoupled() ? "; decoupled" : "; coupled")
      << "\n";
}

std::string kappa_text(const ilc::Vector& k) {
  if (k.size() == 1) return short_number(k[0]);
  std::vector<std::string> s;
  for (double x : k) s.push_back(short_number(x));
  return "[" + join(s) + "]";
}

/// The curves of one plant of a group for ilc check --plot, on `points` frequencies in [0, pi]:
/// sigma_max of T(e^{iw}) at K = kappa_min I and at K = kappa_max I; with a gain per output (and
/// more than one output) also the largest over the corners of the gain box (T is affine in K, so
/// sigma_max, convex in K, is largest at a corner: the curve bounds every gain the filter can
/// reach); and the relative model error sigma_max(P - G) / sigma_max(G).
std::string group_plot_plant(const ilc::MimoTrialMap& map, const ilc::TransferMatrix& G,
                             const ilc::TransferMatrix& P, const std::string& name, bool kalman,
                             bool per_output, double kmin, double kmax,
                             const ilc::MimoMapReport& r) {
  constexpr int points = 512;
  const int m = G.outputs();
  const Eigen::Index gains = per_output ? m : 1;
  auto sigma_max = [](const Eigen::MatrixXcd& A) {
    return Eigen::JacobiSVD<Eigen::MatrixXcd>(A).singularValues()(0);
  };
  // The gains evaluated: K = kappa_min I first and K = kappa_max I last; with the box, every
  // corner in between (mask 0 and mask 2^m - 1 are the two uniform gains).
  const bool box = kalman && per_output && m > 1;
  std::vector<ilc::Vector> gain_points;
  if (box) {
    for (unsigned mask = 0; mask < (1u << m); ++mask) {
      ilc::Vector k(m);
      for (int i = 0; i < m; ++i) k[i] = (mask >> i) & 1u ? kmax : kmin;
      gain_points.push_back(std::move(k));
    }
  } else {
    gain_points = {ilc::Vector::Constant(gains, kalman ? kmin : 1.0),
                   ilc::Vector::Constant(gains, kalman ? kmax : 1.0)};
  }
  std::vector<double> w(points), t_lo(points), t_hi(points), t_box(box ? points : 0), rel(points);
  for (int i = 0; i < points; ++i) {
    const double omega = std::numbers::pi * i / (points - 1);
    w[i] = static_cast<double>(i) / (points - 1);
    double worst = 0.0;
    for (std::size_t c = 0; c < gain_points.size(); ++c) {
      const double sigma = sigma_max(ilc::mimo_trial_map_response(map, P, omega, gain_points[c]));
      if (c == 0) t_lo[i] = sigma;
      if (c + 1 == gain_points.size()) t_hi[i] = sigma;
      worst = std::max(worst, sigma);
    }
    if (box) t_box[i] = worst;
    const Eigen::MatrixXcd Gw = G.frequency_response(omega);
    const double g = sigma_max(Gw);
    rel[i] = g > 0.0 ? sigma_max(P.frequency_response(omega) - Gw) / g : NAN;
  }
  std::string s = "{\"plant\": " + json_string(name) + ", \"frequency\": " + json_list(w) +
                  ", \"t_kappa_min\": " + json_list(t_lo) + ", \"t_kappa_max\": " + json_list(t_hi);
  if (box) s += ", \"t_box\": " + json_list(t_box);
  return s + ", \"relative_error\": " + json_list(rel) + ", \"norm\": " + json_number(r.norm) +
         ", \"method\": " + json_string(ilc::to_string(r.method)) + "}";
}

/// ilc check (with_maps) and ilc design JOB.yaml for one group: the model, the design, and the
/// block trial-to-trial map on the model and on each plant the --plant options make of it (a
/// --plant for an axis of the group replaces that axis's diagonal entry G_ii of the model).
void check_group(const Job& job, const GroupSpec& g, const std::vector<Plant>& plants,
                 const CheckOptions& o, std::optional<ilc::MapMethod> method, bool with_maps,
                 std::ostream& out, std::vector<std::string>& warnings, std::string& json,
                 bool& first_json, std::string& plot) {
  const AxisSpec& d = g.design;
  const bool kalman = is_kalman(d.algorithm);
  const std::vector<std::string> names = group_axis_names(job, g);
  const std::string title = "group " + g.name + " (" + join(names) + ")";
  std::string names_json;  // ["joint3", "joint2"] without the brackets, for --json and --plot
  for (std::size_t i = 0; i < names.size(); ++i)
    names_json += std::string(i ? ", " : "") + json_string(names[i]);
  if (!o.json) {
    out << title << " (" << to_string(d.algorithm);
    if (kalman)
      out << ", gain "
          << (g.gain_structure == ilc::GainStructure::per_output ? "per_output" : "scalar");
    out << "):\n";
    print_group_model(g, names, out);
    if (kalman) {
      print_group_kalman_summary(job, g, names, out);
    } else {
      out << "  " << family_summary(d) << "\n";
      if (d.algorithm == AlgorithmKind::gradient)
        out << "  Q: "
            << (d.q_filter ? "Butterworth order " + std::to_string(d.q_filter->order) +
                                 ", cutoff " + format_number(d.q_filter->cutoff) + " on each axis"
                           : std::string("identity"))
            << "\n";
    }
  }
  if (kalman && d.algorithm == AlgorithmKind::adaptive && d.delta_g == 0.0)
    warnings.push_back(where(job, g, "algorithm") +
                       ": algorithm adaptive with delta_g 0 is the kalman algorithm (r_Delta,k = "
                       "r_delta_d); delta_g > 0 makes kappa rise when u changes");
  const bool weighted = kalman || d.algorithm == AlgorithmKind::norm_optimal;
  const std::optional<FilterSpec>& filter = weighted ? d.weight_filter : d.q_filter;
  if (o.band && filter && filter->cutoff > *o.band)
    warnings.push_back(where(job, g, weighted ? "weight_filter" : "q_filter") + ": cutoff " +
                       format_number(filter->cutoff) + " is above the band " +
                       format_number(*o.band) + " where the model was identified");
  if (!with_maps) return;
  const std::optional<ilc::MimoTrialMap> map =
      library_call(where(job, g, "algorithm"), [&] { return group_trial_map(g, job.samples); });
  if (!map) {
    if (!o.json)
      out << "  no group map for algorithm " << to_string(d.algorithm)
          << " in the library: not analysed\n";
    if (o.plot)
      warnings.push_back("--plot: group " + g.name + " (" + std::string(to_string(d.algorithm)) +
                         ") has no trial-to-trial map in the library: not drawn");
    return;
  }
  std::vector<std::pair<std::string, ilc::TransferMatrix>> cases{{"model", *g.model}};
  for (const auto& p : plants) {
    const auto it = std::find(names.begin(), names.end(), p.axis);
    if (it == names.end()) continue;
    const int i = static_cast<int>(it - names.begin());
    std::vector<std::vector<ilc::TransferFunction>> entries = g.model->entries();
    entries[i][i] = p.P;
    cases.emplace_back(p.axis + "=" + p.text, ilc::TransferMatrix(std::move(entries)));
  }
  const auto [kmin, kmax] = kalman ? kappa_range(g) : std::pair<double, double>{NAN, NAN};
  std::optional<bool> model_monotonic;
  std::string plot_plants;
  for (const auto& plant_case : cases) {
    // Named references, not a structured binding: clang 14 cannot capture one in a lambda.
    const std::string& name = plant_case.first;
    const ilc::TransferMatrix& P = plant_case.second;
    const ilc::MimoMapReport r = library_call(where(job, g, "algorithm") + ": plant " + name, [&] {
      return ilc::analyse_mimo_trial_map(*map, P, job.samples, method);
    });
    if (name == "model")
      model_monotonic = r.monotonic();
    else if (model_monotonic && *model_monotonic && !r.monotonic())
      warnings.push_back(where(job, g, "algorithm") +
                         ": monotonic for the model but not for plant " + name + " (norm " +
                         short_number(r.norm) + ")");
    if (o.plot) {
      // Copies: clang 14 cannot capture a structured binding in a lambda.
      const double lo = kmin, hi = kmax;
      plot_plants +=
          std::string(plot_plants.empty() ? "" : ", ") +
          library_call(where(job, g, "algorithm") + ": plant " + name, [&] {
            return group_plot_plant(*map, *g.model, P, name, kalman,
                                    g.gain_structure == ilc::GainStructure::per_output, lo, hi, r);
          });
    }
    if (o.json) {
      json += std::string(first_json ? "" : ", ") + "{\"group\": " + json_string(g.name) +
              ", \"axes\": [" + names_json + "], \"plant\": " + json_string(name) +
              ", \"method\": " + json_string(ilc::to_string(r.method)) +
              ", \"rho\": " + json_number(r.rho) + ", \"norm\": " + json_number(r.norm) +
              ", \"converges\": " + (r.converges() ? "true" : "false") +
              ", \"monotonic\": " + (r.monotonic() ? "true" : "false") +
              ", \"kappa_min\": " + json_number(kmin) + ", \"kappa_max\": " + json_number(kmax);
      if (kalman)
        json += ", \"kappa_rho\": " + json_list(r.kappa_rho_per_output) +
                ", \"kappa_norm\": " + json_list(r.kappa_norm_per_output);
      if (r.map == ilc::MapKind::error)
        json += ", \"map\": \"error\", \"error_from\": " + std::to_string(r.error_from) +
                ", \"input_rho\": " + json_number(r.input_rho) +
                ", \"input_norm\": " + json_number(r.input_norm);
      json += "}";
      first_json = false;
      continue;
    }
    out << "  plant " << name << ": method " << ilc::to_string(r.method) << ", rho "
        << short_number(r.rho) << ", norm " << short_number(r.norm);
    if (kalman) out << " (at kappa " << kappa_text(r.kappa_norm_per_output) << ")";
    if (r.map == ilc::MapKind::error) {
      out << " of the error map";
      if (r.method == ilc::MapMethod::lifted && r.error_from > 0)
        out << " on the samples t >= " << r.error_from;
      out << " (the input map: rho " << short_number(r.input_rho) << ", norm "
          << short_number(r.input_norm) << ")";
    }
    out << ": " << (r.converges() ? "converges" : "DOES NOT CONVERGE") << ", "
        << (r.monotonic() ? "monotonic" : "not monotonic") << "\n";
  }
  if (o.plot) {
    plot += std::string(plot.empty() ? "" : ", ") + "{\"group\": " + json_string(g.name) +
            ", \"axes\": [" + names_json +
            "], \"algorithm\": " + json_string(std::string(to_string(d.algorithm))) +
            ", \"kalman\": " + (kalman ? "true" : "false") +
            ", \"kappa_min\": " + json_number(kmin) + ", \"kappa_max\": " + json_number(kmax) +
            ", \"cutoff\": " + json_number(filter ? filter->cutoff : NAN) +
            ", \"band\": " + json_number(o.band.value_or(NAN)) + ", \"plants\": [" + plot_plants +
            "]}";
  }
}

int run_check(const CheckOptions& o, std::ostream& out, std::ostream& err, bool with_maps) {
  const Job job = parse_job(read_file(o.job), o.job.string());
  std::vector<Plant> plants;
  for (const auto& s : o.plants) plants.push_back(parse_plant(s, job));
  if (o.band)
    require_option(std::isfinite(*o.band) && *o.band > 0 && *o.band <= 1, "--band",
                   format_number(*o.band), "a fraction of Nyquist in (0, 1]");
  std::optional<ilc::MapMethod> method;
  if (o.method == "lifted") method = ilc::MapMethod::lifted;
  if (o.method == "frequency") method = ilc::MapMethod::frequency;
  std::vector<std::string> warnings;
  std::string json = "[", plot = "{\"samples\": " + std::to_string(job.samples) + ", \"axes\": [";
  std::string group_plot;  // the groups' entries of the --plot data
  bool first_json = true;
  bool first_plot = true;
  for (std::size_t ai = 0; ai < job.axes.size(); ++ai) {
    // A group is checked as one, where its first axis is in the job's order.
    if (const auto gi = group_index(job, static_cast<int>(ai))) {
      const GroupSpec& g = job.groups[*gi];
      if (static_cast<int>(ai) == *std::min_element(g.axes.begin(), g.axes.end()))
        check_group(job, g, plants, o, method, with_maps, out, warnings, json, first_json,
                    group_plot);
      continue;
    }
    const AxisSpec& a = job.axes[ai];
    const bool kalman = is_kalman(a.algorithm);
    if (!o.json) out << a.name << " (" << to_string(a.algorithm) << "):\n";
    std::optional<ilc::TransferFunction> G;
    if (needs_model(a.algorithm) || !a.num.empty()) {
      G = ilc::TransferFunction(a.num, a.den);
      if (!o.json) print_model_summary(*G, out);
    }
    if (kalman) {
      if (!o.json) print_kalman_summary(job, a, out);
      if (a.algorithm == AlgorithmKind::adaptive && a.delta_g == 0.0)
        warnings.push_back(
            where(job, a, "algorithm") +
            ": algorithm adaptive with delta_g 0 is the kalman algorithm (r_Delta,k = r_delta_d); "
            "delta_g > 0 makes kappa rise when u changes");
    } else if (!o.json) {
      if (a.algorithm != AlgorithmKind::traditional) out << "  " << family_summary(a) << "\n";
      if (a.algorithm != AlgorithmKind::norm_optimal && a.algorithm != AlgorithmKind::model_free)
        out << "  Q: "
            << (a.q_filter ? "Butterworth order " + std::to_string(a.q_filter->order) +
                                 ", cutoff " + format_number(a.q_filter->cutoff)
                           : std::string("identity"))
            << (a.algorithm == AlgorithmKind::traditional
                    ? "; L: " + format_number(a.l_gain) + " q^" + std::to_string(a.l_shift)
                    : std::string())
            << "\n";
    }
    if (a.constraints && !o.json) {
      const ilc::InputConstraints& c = *a.constraints;
      auto bound = [](const std::optional<double>& v) {
        return v ? format_number(*v) : std::string("none");
      };
      out << "  constraints: u_min " << bound(c.u_min) << ", u_max " << bound(c.u_max)
          << ", du_max " << bound(c.du_max)
          << "; u_{k+1} is the constrained optimum (QP to KKT residual 1e-9); the maps below are "
             "of the unconstrained law, which it is while no bound is active\n";
    }
    const bool weighted = kalman || a.algorithm == AlgorithmKind::norm_optimal;
    const std::optional<FilterSpec>& filter = weighted ? a.weight_filter : a.q_filter;
    if (o.band && filter && filter->cutoff > *o.band)
      warnings.push_back(where(job, a, weighted ? "weight_filter" : "q_filter") + ": cutoff " +
                         format_number(filter->cutoff) + " is above the band " +
                         format_number(*o.band) + " where the model was identified");
    if (!with_maps) continue;
    std::vector<std::pair<std::string, ilc::TransferFunction>> cases;
    if (G) cases.emplace_back("model", *G);
    for (const auto& p : plants)
      if (p.axis == a.name) cases.emplace_back(p.text, p.P);
    const bool model_free = a.algorithm == AlgorithmKind::model_free;
    if (cases.empty() && !o.json && model_free)
      out << "  no model given (none is needed): give one in the job or --plant " << a.name
          << "=NUM/DEN to see the gradient map with it as the true plant\n";
    else if (cases.empty() && !o.json)
      out << "  no model in the job for algorithm " << to_string(a.algorithm) << ": give --plant "
          << a.name << "=NUM/DEN to check it\n";
    const ilc::TrialMap map =
        library_call(where(job, a, "algorithm"), [&] { return trial_map(a, job.samples); });
    const auto [kmin, kmax] = kalman ? kappa_range(a) : std::pair<double, double>{NAN, NAN};
    std::optional<bool> model_monotonic;
    std::string plot_plants;
    for (const auto& plant_case : cases) {
      // Named references, not a structured binding: clang 14 (the fuzz build) cannot capture
      // a structured binding in the lambda below.
      const std::string& name = plant_case.first;
      const ilc::TransferFunction& P = plant_case.second;
      // model_free: the gradient law with the true plant itself as the model (G^T measured).
      const ilc::TrialMap plant_map =
          model_free ? ilc::TrialMap(ilc::GradientMap{P, a.mf_step, std::nullopt}) : map;
      if (a.algorithm == AlgorithmKind::traditional) {
        const int delay = ilc::summarize_model(P).delay;
        if (a.l_shift < delay)
          warnings.push_back(where(job, a, "l_filter") + ": l_filter shift " +
                             std::to_string(a.l_shift) + " is shorter than the delay " +
                             std::to_string(delay) + " of plant " + name);
      }
      const ilc::MapReport r = library_call(where(job, a, "algorithm") + ": plant " + name, [&] {
        return ilc::analyse_trial_map(plant_map, P, job.samples, method);
      });
      if (name == "model")
        model_monotonic = r.monotonic();
      else if (model_monotonic && *model_monotonic && !r.monotonic())
        warnings.push_back(where(job, a, "algorithm") +
                           ": monotonic for the model but not for plant " + name + " (norm " +
                           short_number(r.norm) + ")");
      if (o.json) {
        json += std::string(first_json ? "" : ", ") + "{\"axis\": " + json_string(a.name) +
                ", \"plant\": " + json_string(name) +
                ", \"method\": " + json_string(ilc::to_string(r.method)) +
                ", \"rho\": " + json_number(r.rho) + ", \"norm\": " + json_number(r.norm) +
                ", \"converges\": " + (r.converges() ? "true" : "false") +
                ", \"monotonic\": " + (r.monotonic() ? "true" : "false") +
                ", \"kappa_min\": " + json_number(kmin) + ", \"kappa_max\": " + json_number(kmax);
        // rho and norm of the error map (ilc::MapKind::error): say so, with the input map's.
        if (r.map == ilc::MapKind::error)
          json += ", \"map\": \"error\", \"error_from\": " + std::to_string(r.error_from) +
                  ", \"input_rho\": " + json_number(r.input_rho) +
                  ", \"input_norm\": " + json_number(r.input_norm);
        json += "}";
        first_json = false;
      } else {
        out << "  plant " << name << ": method " << ilc::to_string(r.method) << ", rho "
            << short_number(r.rho) << ", norm " << short_number(r.norm);
        if (kalman) out << " (at kappa " << short_number(r.kappa_norm) << ")";
        if (r.map == ilc::MapKind::error) {
          out << " of the error map";
          if (r.method == ilc::MapMethod::lifted && r.error_from > 0)
            out << " on the samples t >= " << r.error_from;
          out << " (the input map: rho " << short_number(r.input_rho) << ", norm "
              << short_number(r.input_norm) << ")";
        }
        out << ": " << (r.converges() ? "converges" : "DOES NOT CONVERGE") << ", "
            << (r.monotonic() ? "monotonic" : "not monotonic") << "\n";
      }
      if (o.plot) {
        constexpr int points = 512;
        std::vector<double> w(points), t_lo(points), t_hi(points), rel(points);
        for (int i = 0; i < points; ++i) {
          w[i] = std::numbers::pi * i / (points - 1);
          t_lo[i] = std::abs(ilc::trial_map_response(plant_map, P, w[i], kalman ? kmin : 1.0));
          t_hi[i] = std::abs(ilc::trial_map_response(plant_map, P, w[i], kalman ? kmax : 1.0));
          rel[i] =
              G ? std::abs(ilc::frequency_response(P, w[i]) - ilc::frequency_response(*G, w[i])) /
                      std::abs(ilc::frequency_response(*G, w[i]))
                : NAN;
        }
        for (double& x : w) x /= std::numbers::pi;
        plot_plants +=
            std::string(plot_plants.empty() ? "" : ", ") + "{\"plant\": " + json_string(name) +
            ", \"frequency\": " + json_list(w) + ", \"t_kappa_min\": " + json_list(t_lo) +
            ", \"t_kappa_max\": " + json_list(t_hi) + ", \"relative_error\": " + json_list(rel) +
            ", \"norm\": " + json_number(r.norm) +
            ", \"method\": " + json_string(ilc::to_string(r.method)) + "}";
      }
    }
    if (o.plot) {
      plot += std::string(first_plot ? "" : ", ") + "{\"axis\": " + json_string(a.name) +
              ", \"algorithm\": " + json_string(std::string(to_string(a.algorithm))) +
              ", \"kappa_min\": " + json_number(kmin) + ", \"kappa_max\": " + json_number(kmax) +
              ", \"cutoff\": " + json_number(filter ? filter->cutoff : NAN) +
              ", \"band\": " + json_number(o.band.value_or(NAN)) + ", \"plants\": [" + plot_plants +
              "]}";
      first_plot = false;
    }
  }
  if (o.json) out << json << "]\n";
  for (const auto& w : warnings) err << "warning: " << w << "\n";
  if (o.plot) {
    make_directory(*o.plot, "--plot");
    const fs::path data = *o.plot / "check-data.json";
    write_file_atomic(data, plot + "], \"groups\": [" + group_plot + "]}\n");
    run_plot_script("check", data, *o.plot);
    if (!o.json) out << "figures: " << o.plot->string() << "\n";
  }
  return exit_ok;
}

// ---------------------------------------------------------------------------------------------
// ilc plot

struct PlotOptions {
  fs::path store;
  fs::path out;
  std::string trials;
};

int run_plot(const PlotOptions& o, std::ostream& out) {
  Store store(o.store, Store::Access::read_only);
  const Job job = parse_job(store.job_yaml(), store.job_source());
  const std::vector<VectorXd> refs = store.references();
  std::vector<HistoryRow> rows = store.history();
  // Model-free adjoint trials are perturbed on purpose: the learning curve is the nominal one.
  std::erase_if(
      rows, [](const HistoryRow& r) { return r.trial.abandoned || r.kind == TrialKind::adjoint; });
  if (rows.empty())
    throw InputError(o.store.string() +
                     ": no trials recorded yet, expected at least one `ilc update`");
  long last = 0;
  for (const auto& r : rows) last = std::max(last, r.trial.iteration);
  // The first and the last trial whose signals are kept (all but the last may be pruned).
  long first = last;
  for (const auto& r : rows)
    if (!r.trial.pruned) first = std::min(first, r.trial.iteration);
  std::vector<long> chosen{first};
  if (last != first) chosen.push_back(last);
  if (!o.trials.empty()) {
    for (const std::string& t : split(o.trials, ',')) {
      const auto k = parse_integer(t);
      if (!k || *k < 0 || *k > last)
        throw InputError("--trials '" + o.trials + "': trial '" + t +
                         "' is not recorded, expected integers in 0.." + std::to_string(last));
      if (std::find(chosen.begin(), chosen.end(), *k) == chosen.end())
        chosen.push_back(static_cast<long>(*k));
    }
  }
  const int naxes = static_cast<int>(job.axes.size());
  std::vector<std::vector<VectorXd>> errors(naxes);
  for (long k : chosen) {
    const auto info = store.trial_at(k);
    if (!info)
      throw InputError("--trials: trial " + std::to_string(k) + " is not in " + o.store.string());
    const std::vector<AxisRecord> rec = store.load(info->trial, naxes, true);
    for (int a = 0; a < naxes; ++a)
      errors[a].push_back(refs[a].size() ? VectorXd(rec[a].measured - refs[a]) : rec[a].measured);
  }
  std::string data = "{\"samples\": " + std::to_string(job.samples) +
                     ", \"sample_time\": " + json_number(job.sample_time.value_or(NAN)) +
                     ", \"axes\": [";
  for (int a = 0; a < naxes; ++a) {
    const AxisSpec& s = job.axes[a];
    const bool kalman = is_kalman(s.algorithm);
    std::vector<double> it, n2, ninf, kappa, p, free_kappa, free_p;
    for (const auto& r : rows) {
      if (r.axis != a) continue;
      it.push_back(static_cast<double>(r.trial.iteration));
      n2.push_back(r.norm_2);
      ninf.push_back(r.norm_inf);
      kappa.push_back(r.kappa.value_or(NAN));
      p.push_back(r.p.value_or(NAN));
    }
    if (kalman) {
      for (long k = 0; k <= last; ++k) {
        const double pk = s.algorithm == AlgorithmKind::fixed_gain
                              ? NAN
                              : ilc::p_after(k, s.p0, s.r_n, s.r_delta_d);
        free_p.push_back(pk);
        free_kappa.push_back(s.algorithm == AlgorithmKind::fixed_gain ? s.kappa
                                                                      : ilc::kappa_of(pk, s.r_n));
      }
    }
    data += std::string(a ? ", " : "") + "{\"axis\": " + json_string(s.name) +
            ", \"algorithm\": " + json_string(std::string(to_string(s.algorithm))) +
            ", \"noise_floor\": " +
            json_number(kalman ? std::sqrt(static_cast<double>(job.samples) * s.r_n) : NAN) +
            ", \"iteration\": " + json_list(it) + ", \"norm_2\": " + json_list(n2) +
            ", \"norm_inf\": " + json_list(ninf) + ", \"kappa\": " + json_list(kappa) +
            ", \"p\": " + json_list(p) + ", \"free_kappa\": " + json_list(free_kappa) +
            ", \"free_p\": " + json_list(free_p) + ", \"errors\": [";
    for (std::size_t c = 0; c < chosen.size(); ++c)
      data += std::string(c ? ", " : "") + "{\"iteration\": " + std::to_string(chosen[c]) +
              ", \"z\": " + json_list(errors[a][c]) + "}";
    data += "]}";
  }
  data += "]}\n";
  make_directory(o.out, "--out");
  const fs::path file = o.out / "plot-data.json";
  write_file_atomic(file, data);
  run_plot_script("learning", file, o.out);
  out << "figures: " << o.out.string() << " (trials " <<
      [&] {
        std::vector<std::string> s;
        for (long k : chosen) s.push_back(std::to_string(k));
        return join(s, ",");
      }()
      << " of 0.." << last << ")\n";
  return exit_ok;
}

}  // namespace

WorkflowDispatch add_workflow_commands(CLI::App& app) {
  auto excite = std::make_shared<ExciteOptions>();
  auto* c_excite =
      app.add_subcommand("excite", "Write an input for the identification trial, within +-A");
  c_excite->add_option("--samples", excite->samples, "Samples n")->required()->type_name("N");
  c_excite->add_option("--amplitude", excite->amplitude, "Bound A on |u|")
      ->required()
      ->type_name("A");
  c_excite->add_option("--kind", excite->kind, "prbs | steps | multisine")
      ->required()
      ->check(CLI::IsMember({"prbs", "steps", "multisine"}));
  c_excite->add_option("--band", excite->band, "Upper band edge, a fraction of Nyquist in (0, 1]")
      ->capture_default_str();
  c_excite->add_option("--seed", excite->seed, "Random seed")->capture_default_str();
  c_excite->add_option("--axes", excite->axes, "Column names, comma separated")
      ->required()
      ->type_name("A,B");
  c_excite->add_flag("--group", excite->group,
                     "The axes are one group: uncorrelated columns (prbs: whole periods)");
  c_excite->add_option("--out", excite->out, "The CSV file to write")
      ->required()
      ->type_name("U.csv");
  c_excite->add_option("--sample-time", excite->sample_time, "Also write a time column (seconds)");

  auto identify = std::make_shared<IdentifyOptions>();
  auto* c_identify =
      app.add_subcommand("identify", "ARX models of each axis from an identification trial");
  c_identify->add_option("--input", identify->input, "The input applied (CSV)")
      ->required()
      ->type_name("U.csv");
  c_identify->add_option("--output", identify->output, "The output measured (CSV)")
      ->required()
      ->type_name("Y.csv");
  c_identify->add_option("--order", identify->order, "ARX orders NA,NB")
      ->required()
      ->type_name("NA,NB");
  c_identify->add_option("--delay", identify->delay, "Input delay NK in samples")
      ->capture_default_str();
  c_identify->add_option("--axis", identify->axis, "Identify only this axis");
  c_identify
      ->add_option("--group", identify->group,
                   "One MIMO ARX model of these axes (each output on all inputs) and its "
                   "groups: entry")
      ->type_name("A,B[,C]");
  c_identify->add_option("--name", identify->name,
                         "The group's name in its groups: entry (default: group)");
  c_identify
      ->add_option("--band", identify->band,
                   "Band (fraction of Nyquist) for the model-error maximum")
      ->capture_default_str();
  c_identify
      ->add_option("--error-order", identify->error_order,
                   "FIR order of the model-error model (0: min(30, N/4))")
      ->capture_default_str();
  c_identify->add_flag("--json", identify->json,
                       "A JSON list of {axis, num, den, fit_percent, residual_variance}; with "
                       "--group one {group, axes, transfer, fit_percent, prediction_fit_percent, "
                       "residual_variance}");

  auto noise = std::make_shared<NoiseOptions>();
  auto* c_noise =
      app.add_subcommand("noise", "r_n per axis from repeated trials with the same input");
  c_noise->add_option("--measured", noise->measured, "Two or more measured outputs (CSV)")
      ->required()
      ->expected(1, -1);
  c_noise->add_flag("--json", noise->json, "A JSON list of {axis, r_n, degrees, relative_std}");

  auto check = std::make_shared<CheckOptions>();
  auto* c_check = app.add_subcommand(
      "check", "Check a job's design: model, Kalman gains, convergence on plants");
  c_check->add_option("job", check->job, "The job file")->required()->type_name("JOB.yaml");
  c_check
      ->add_option("--plant", check->plants,
                   "A true plant AXIS=NUM/DEN (powers of q^-1), repeatable")
      ->type_name("AXIS=NUM/DEN");
  c_check->add_flag("--json", check->json,
                    "A JSON list of {axis, plant, method, rho, norm, converges, monotonic, "
                    "kappa_min, kappa_max}");
  c_check
      ->add_option("--plot", check->plot, "Draw |T(e^iw)| per axis and plant into this directory")
      ->type_name("DIR");
  c_check
      ->add_option("--method", check->method,
                   "auto (lifted up to 1000 samples) | lifted | frequency")
      ->check(CLI::IsMember({"auto", "lifted", "frequency"}))
      ->capture_default_str();
  c_check->add_option("--band", check->band,
                      "The band where the models were identified (fraction of Nyquist)");

  auto plot = std::make_shared<PlotOptions>();
  auto* c_plot = app.add_subcommand("plot", "PNG figures of the learning recorded in a store");
  c_plot->add_option("--store", plot->store, "The store")->required()->type_name("STORE.db");
  c_plot->add_option("--out", plot->out, "The directory for the figures")
      ->required()
      ->type_name("DIR");
  c_plot->add_option("--trials", plot->trials, "Trials to draw besides the first and the last")
      ->type_name("K,...");

  // The job-file form of `ilc design`.
  auto design_job = std::make_shared<fs::path>();
  CLI::App* c_design = app.get_subcommand("design");
  CLI::Option* o_job =
      c_design->add_option("job", *design_job, "A job file: print its per-axis design summary")
          ->type_name("JOB.yaml");
  CLI::Option* o_rn = c_design->get_option("--r-n");
  o_rn->required(false);

  return [=](std::ostream& out, std::ostream& err) -> std::optional<int> {
    if (c_excite->parsed()) return run_excite(*excite, out);
    if (c_identify->parsed()) return run_identify(*identify, out);
    if (c_noise->parsed()) return run_noise(*noise, out);
    if (c_check->parsed()) return run_check(*check, out, err, true);
    if (c_plot->parsed()) return run_plot(*plot, out);
    if (c_design->parsed()) {
      if (o_job->count()) {
        if (o_rn->count() || c_design->get_option("--r-delta-d")->count() ||
            c_design->get_option("--kappa-inf")->count())
          throw InputError(
              "design: give a job file or --r-n with --r-delta-d / --kappa-inf, not both");
        CheckOptions c;
        c.job = *design_job;
        return run_check(c, out, err, false);
      }
      if (!o_rn->count())
        throw InputError("design: --r-n is required (or give a job file: ilc design JOB.yaml)");
    }
    return std::nullopt;
  };
}

}  // namespace ilc::app
