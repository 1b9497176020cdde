#include "commands.hpp"

#include "csv.hpp"
#include "errors.hpp"
#include "files.hpp"
#include "job.hpp"
#include "numbers.hpp"
#include "store.hpp"

#include <ilc/design.hpp>
#include <ilc/types.hpp>

#ifdef ILC_HAVE_ROBOT
#include <ilc/robot/experiment.hpp>
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <mutex>
#include <ostream>
#include <sstream>
#include <thread>
#include <unistd.h>

namespace ilc::app {
namespace {

using Eigen::VectorXd;

/// The job as kept in the store (validated again: the store holds the verbatim text).
struct OpenedJob {
  Job job;
  std::vector<VectorXd> references;
};

OpenedJob open_job(Store& store) {
  OpenedJob j{parse_job(store.job_yaml(), store.job_source()), store.references()};
  if (j.references.size() != j.job.axes.size())
    throw Failure(store.path() + ": the store is damaged: " + std::to_string(j.references.size()) +
                  " axes stored, the job has " + std::to_string(j.job.axes.size()));
  return j;
}

/// An output file must be creatable: checked before the store is touched, so that a typo in
/// --out never leaves a recorded trial without its output.
void require_writable_output(const std::filesystem::path& out, const char* option) {
  const auto dir = out.parent_path().empty() ? std::filesystem::path(".") : out.parent_path();
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw InputError(std::string(option) + " " + out.string() + ": directory " + dir.string() +
                     " does not exist, expected an existing directory");
  if (std::filesystem::is_directory(out, ec))
    throw InputError(std::string(option) + " " + out.string() + ": is a directory, expected a file name");
  if (::access(dir.c_str(), W_OK) != 0)
    throw InputError(std::string(option) + " " + out.string() + ": directory " + dir.string() + " is not writable");
}

std::optional<double> time_step(const Job& job) {
  return job.time_column ? job.sample_time : std::nullopt;
}

/// Runs f(a) for every axis on its own thread; rethrows the first axis's exception (in axis
/// order, so that messages are deterministic).
template <class F>
void for_each_axis_parallel(std::size_t axes, F&& f) {
  std::vector<std::exception_ptr> errors(axes);
  if (axes == 1) {
    try {
      f(std::size_t{0});
    } catch (...) {
      errors[0] = std::current_exception();
    }
  } else {
    std::vector<std::thread> threads;
    threads.reserve(axes);
    for (std::size_t a = 0; a < axes; ++a)
      threads.emplace_back([&, a] {
        try {
          f(a);
        } catch (...) {
          errors[a] = std::current_exception();
        }
      });
    for (auto& t : threads) t.join();
  }
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

bool bitwise_equal(const VectorXd& a, const VectorXd& b) {
  return a.size() == b.size() &&
         (a.size() == 0 || std::memcmp(a.data(), b.data(), static_cast<std::size_t>(a.size()) * sizeof(double)) == 0);
}

std::string opt(const std::optional<double>& v) { return v ? format_number(*v) : std::string("-"); }

/// Phase timings on stderr when ILC_TIMING is set (for scripts/bench-update.sh).
class PhaseTimer {
 public:
  explicit PhaseTimer(std::ostream& err) : err_(err), on_(std::getenv("ILC_TIMING") != nullptr) {}
  bool on() const { return on_; }
  void operator()(const char* phase) {
    if (!on_) return;
    const auto now = std::chrono::steady_clock::now();
    err_ << "ilc: timing: " << phase << " " << std::chrono::duration<double>(now - last_).count() << " s\n";
    last_ = now;
  }

 private:
  std::ostream& err_;
  bool on_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

/// Rethrows library argument errors (bad data reaching the algorithm) as input errors.
template <class F>
auto library_call(const std::string& context, F&& f) {
  try {
    return f();
  } catch (const ilc::InvalidArgument& e) {
    throw InputError(context + ": " + e.what());
  }
}

}  // namespace

int run_init(const InitOptions& o, std::ostream& out, std::ostream& err) {
  const std::string text = read_file(o.job);
  require_writable_output(o.out, "--out");
  require_writable_output(o.store, "--store");
  const Job job = parse_job(text, o.job.string());
  const auto names = job.axis_names();
  const Eigen::Index n = job.samples;
  for (const auto& w : job.warnings) err << "ilc: warning: " << w << "\n";

  // The store exists already: with this very job and no trial yet, write u_0 again (the
  // recovery when init was killed before its output was complete); otherwise refuse.
  std::error_code ec;
  if (std::filesystem::exists(o.store, ec)) {
    Store store(o.store);
    if (store.job_yaml() != text)
      throw InputError(o.store.string() + ": the store exists already and holds another job, expected a new store file");
    if (store.last_active_trial() || !store.trials().empty())
      throw InputError(o.store.string() + ": the store exists already and has trials recorded, expected a new store file");
  }

  // References, relative to the job file.
  std::vector<VectorXd> references(job.axes.size());
  const auto base = o.job.parent_path();
  for (std::size_t a = 0; a < job.axes.size(); ++a) {
    const AxisSpec& ax = job.axes[a];
    if (!ax.reference) continue;
    std::filesystem::path ref = *ax.reference;
    if (ref.is_relative()) ref = base / ref;
    std::vector<VectorXd> cols;
    try {
      cols = read_signals(ref, names, n, false);
    } catch (const InputError& e) {
      throw InputError(std::string(e.what()) + " (reference of axis " + ax.name + ", " + job.source + ":" +
                       std::to_string(ax.key_lines.at("reference")) + ")");
    }
    if (cols[a].size() == 0)
      throw InputError(ref.string() + ":1:1: missing column '" + ax.name + "' for axis " + ax.name +
                       ", expected the header to name it (reference given at " + job.source + ":" +
                       std::to_string(ax.key_lines.at("reference")) + ")");
    references[a] = std::move(cols[a]);
  }

  // Build every algorithm once: the library validates the design.
  std::vector<VectorXd> u0(job.axes.size());
  std::vector<std::string> algorithms;
  for (const auto& ax : job.axes) algorithms.emplace_back(to_string(ax.algorithm));
  for_each_axis_parallel(job.axes.size(), [&](std::size_t a) {
    auto alg = make_algorithm(job, job.axes[a]);
    u0[a] = alg->initial_state().u;
  });

  if (std::filesystem::exists(o.store, ec)) {
    write_signals(o.out, names, u0, time_step(job));
    err << "ilc: note: " << o.store.string() << " was initialised with this job already; wrote u0 to "
        << o.out.string() << " again\n";
    return exit_ok;
  }
  Store::create(o.store, text, o.job.string(), names, algorithms, references, n);
  write_signals(o.out, names, u0, time_step(job));
  out << "initialised " << o.store.string() << ": " << job.axes.size() << " axes, " << n << " samples; wrote u0 to "
      << o.out.string() << "\n";
  return exit_ok;
}

int run_update(const UpdateOptions& o, std::ostream& out, std::ostream& err) {
  PhaseTimer timer(err);
  Store store(o.store);
  const OpenedJob opened = open_job(store);
  timer("open store and job");
  const Job& job = opened.job;
  const auto names = job.axis_names();
  const Eigen::Index n = job.samples;
  const std::size_t axes = job.axes.size();

  // All input is read and checked before the store is touched.
  require_writable_output(o.out, "--out");
  std::vector<VectorXd> measured = read_signals(o.measured, names, n);
  std::vector<VectorXd> applied_in;
  if (o.applied) applied_in = read_signals(*o.applied, names, n);
  const std::uint64_t hash = hash_signals(measured);
  timer("read input CSV");

  store.begin();
  try {
    const auto last = store.last_active_trial();

    // The measured data of the trial recorded last, submitted again: write its u_{k+1} again.
    if (last && !o.force && last->measured_hash == hash) {
      auto prev = store.load(last->trial, static_cast<int>(axes), true);
      bool same = true;
      for (std::size_t a = 0; a < axes; ++a) same = same && bitwise_equal(prev[a].measured, measured[a]);
      if (same) {
        store.rollback_transaction();
        std::vector<VectorXd> outputs;
        for (auto& r : prev) outputs.push_back(std::move(r.output));
        write_signals(o.out, names, outputs, time_step(job));
        err << "ilc: note: " << o.measured.string() << " holds the measured data of trial " << last->iteration
            << ", recorded already; wrote its u_" << last->iteration + 1 << " to " << o.out.string()
            << " again (use --force to record it as a new trial)\n";
        return exit_ok;
      }
    }

    // The measured data of an earlier trial: a mistake, not a new trial.
    if (const auto same = o.force ? std::nullopt : store.find_measured(hash, measured))
      throw InputError(o.measured.string() + ": the measured data equal those of trial " +
                       std::to_string(same->iteration) + " (recorded " + same->recorded_at +
                       "), expected the data of a new trial (use --force to record them anyway)");

    std::vector<AxisRecord> current;
    if (last) current = store.load(last->trial, static_cast<int>(axes), false);
    timer("load state");

    std::vector<AxisRecord> records(axes);
    std::vector<std::string> clip_notes(axes);
    for_each_axis_parallel(axes, [&](std::size_t a) {
      const AxisSpec& ax = job.axes[a];
      const auto t0 = std::chrono::steady_clock::now();
      auto alg = make_algorithm(job, ax);
      const auto t1 = std::chrono::steady_clock::now();
      ilc::LearningState state = last ? current[a].next : alg->initial_state();
      library_call(o.store.string() + ": axis " + ax.name, [&] {
        alg->validate(state);
        return 0;
      });
      AxisRecord& r = records[a];
      r.measured = std::move(measured[a]);
      if (o.applied) r.applied = std::move(applied_in[a]);
      else r.applied = last ? current[a].output : state.u;
      VectorXd z = opened.references[a].size() ? VectorXd(r.measured - opened.references[a]) : r.measured;
      const VectorXd* applied_ptr = bitwise_equal(r.applied, state.u) ? nullptr : &r.applied;
      const std::string context = (o.applied && applied_ptr ? o.applied->string() + " / " : std::string()) +
                                  o.measured.string() + ": axis " + ax.name;
      r.report = library_call(context, [&] { return alg->step(state, z, applied_ptr); });
      if (timer.on()) {
        const auto t2 = std::chrono::steady_clock::now();
        std::ostringstream s;
        s << "ilc: timing:   axis " << ax.name << ": design " << std::chrono::duration<double>(t1 - t0).count()
          << " s, step " << std::chrono::duration<double>(t2 - t1).count() << " s\n";
        err << s.str();
      }

      // Safety limits: the change from the applied input first, then the bound on |u|.
      r.output = state.u;
      Eigen::Index n_du = 0, n_u = 0;
      if (ax.du_max) {
        for (Eigen::Index t = 0; t < n; ++t) {
          double lo = r.applied[t] - *ax.du_max, hi = r.applied[t] + *ax.du_max;
          double v = std::clamp(r.output[t], lo, hi);
          if (v != r.output[t]) ++n_du, r.output[t] = v;
        }
      }
      if (ax.u_max) {
        for (Eigen::Index t = 0; t < n; ++t) {
          double v = std::clamp(r.output[t], -*ax.u_max, *ax.u_max);
          if (v != r.output[t]) ++n_u, r.output[t] = v;
        }
      }
      r.clipped = n_du + n_u > 0;
      if (r.clipped) {
        std::ostringstream s;
        s << "axis " << ax.name << ": u_" << r.report.iteration + 1;
        if (n_du) s << " changes by more than du_max " << format_number(*ax.du_max) << " at " << n_du << " samples";
        if (n_du && n_u) s << " and";
        if (n_u) s << " exceeds u_max " << format_number(*ax.u_max) << " at " << n_u << " samples";
        s << " (largest |u| " << format_number(state.u.cwiseAbs().maxCoeff()) << ", largest change "
          << format_number((state.u - r.applied).cwiseAbs().maxCoeff()) << ")";
        clip_notes[a] = s.str();
      }
      // Divergence watchdog: consecutive trials in which |z|_2 grew.
      const bool grew = last && r.report.norm_2 > current[a].report.norm_2;
      r.growth = grew ? current[a].growth + 1 : 0;
      r.diverging = r.growth >= ax.diverge_after;
      r.next = std::move(state);
    });

    timer("learning step (all axes)");
    bool any_clipped = false;
    for (const auto& note : clip_notes) any_clipped = any_clipped || !note.empty();
    if (any_clipped && o.strict) {
      store.rollback_transaction();
      std::string all;
      for (const auto& note : clip_notes)
        if (!note.empty()) all += (all.empty() ? "" : "; ") + note;
      throw Failure("refused under --strict, nothing recorded: " + all);
    }

    const long k = records.front().report.iteration;
    for (const auto& r : records)
      if (r.report.iteration != k) throw Failure(o.store.string() + ": the store is damaged: the axes are at different trials");
    store.record(k, hash, o.force, records);
    timer("store writes");
    fault_point("before-commit");
    store.commit();
    fault_point("after-commit");
    timer("commit");

    std::vector<VectorXd> outputs;
    outputs.reserve(axes);
    for (const auto& r : records) outputs.push_back(r.output);
    write_signals(o.out, names, outputs, time_step(job));
    timer("write output CSV");

    for (std::size_t a = 0; a < axes; ++a) {
      const auto& r = records[a];
      if (!clip_notes[a].empty()) err << "ilc: warning: clipped: " << clip_notes[a] << "\n";
      if (r.diverging)
        err << "ilc: warning: axis " << job.axes[a].name << ": |z|_2 has grown for " << r.growth
            << " consecutive trials (now " << format_number(r.report.norm_2) << "); learning may be diverging\n";
    }
    out << "recorded trial " << k << (o.force && last && last->measured_hash == hash ? " (forced)" : "") << "; wrote u_" << k + 1
        << " to " << o.out.string() << "\n";
    for (std::size_t a = 0; a < axes; ++a) {
      const auto& r = records[a].report;
      out << "  " << job.axes[a].name << ": kappa " << opt(r.kappa) << ", p " << opt(r.p) << ", r_delta " << opt(r.r_delta)
          << ", |z|_inf " << format_number(r.norm_inf) << ", |z|_2 " << format_number(r.norm_2) << "\n";
    }
    return exit_ok;
  } catch (...) {
    store.rollback_transaction();
    throw;
  }
}

int run_history(const HistoryOptions& o, std::ostream& out, std::ostream&) {
  Store store(o.store, Store::Access::read_only);
  const auto rows = store.history();
  if (o.json) {
    out << "[";
    bool first = true;
    for (const auto& h : rows) {
      if (h.trial.abandoned) continue;
      out << (first ? "\n" : ",\n");
      first = false;
      auto num = [](const std::optional<double>& v) { return v ? json_number(*v) : std::string("null"); };
      out << "  {\"iteration\": " << h.trial.iteration << ", \"axis\": " << json_string(h.axis_name)
          << ", \"kappa\": " << num(h.kappa) << ", \"p\": " << num(h.p) << ", \"r_delta\": " << num(h.r_delta)
          << ", \"norm_inf\": " << json_number(h.norm_inf) << ", \"norm_2\": " << json_number(h.norm_2) << "}";
    }
    out << (first ? "]\n" : "\n]\n");
    return exit_ok;
  }
  // A table with columns as wide as their widest value.
  std::vector<std::vector<std::string>> table = {{"iteration", "axis", "kappa", "p", "r_delta", "norm_inf", "norm_2", "status"}};
  for (const auto& h : rows) {
    std::string status;
    auto add = [&](const char* s) {
      if (!status.empty()) status += ',';
      status += s;
    };
    if (h.trial.abandoned) add("abandoned");
    if (h.diverging) add("diverging");
    if (h.clipped) add("clipped");
    if (h.trial.forced) add("forced");
    table.push_back({std::to_string(h.trial.iteration), h.axis_name, opt(h.kappa), opt(h.p), opt(h.r_delta),
                     format_number(h.norm_inf), format_number(h.norm_2), status.empty() ? "ok" : status});
  }
  std::vector<std::size_t> width(table.front().size(), 0);
  for (const auto& row : table)
    for (std::size_t c = 0; c < row.size(); ++c) width[c] = std::max(width[c], row[c].size());
  for (const auto& row : table) {
    std::string line;
    for (std::size_t c = 0; c < row.size(); ++c) {
      line += row[c];
      if (c + 1 < row.size()) line += std::string(width[c] - row[c].size() + 2, ' ');
    }
    out << line << "\n";
  }
  return exit_ok;
}

int run_export(const ExportOptions& o, std::ostream& out, std::ostream&) {
  Store store(o.store, Store::Access::read_only);
  const OpenedJob opened = open_job(store);
  const Job& job = opened.job;
  const auto trial = store.trial_at(o.iteration);
  if (!trial) {
    const auto last = store.last_active_trial();
    throw InputError(o.store.string() + ": --iteration " + std::to_string(o.iteration) + ": no such trial, expected " +
                     (last ? "0.." + std::to_string(last->iteration) : std::string("a recorded trial (none yet)")));
  }
  auto records = store.load(trial->trial, static_cast<int>(job.axes.size()), true);
  std::error_code ec;
  std::filesystem::create_directories(o.dir, ec);
  if (ec) throw Failure(o.dir.string() + ": cannot create the directory (" + ec.message() + ")");
  const auto names = job.axis_names();
  auto column = [&](auto get) {
    std::vector<VectorXd> cols;
    for (auto& r : records) cols.push_back(get(r));
    return cols;
  };
  const auto ts = time_step(job);
  write_signals(o.dir / "measured.csv", names, column([](AxisRecord& r) { return r.measured; }), ts);
  write_signals(o.dir / "applied.csv", names, column([](AxisRecord& r) { return r.applied; }), ts);
  write_signals(o.dir / "u_next.csv", names, column([](AxisRecord& r) { return r.output; }), ts);
  bool any_z = false;
  for (const auto& r : records) any_z = any_z || r.next.z_hat.size() > 0;
  std::string files = "measured.csv, applied.csv, u_next.csv";
  if (any_z) {
    write_signals(o.dir / "z_hat_next.csv", names, column([n = job.samples](AxisRecord& r) {
                    return r.next.z_hat.size() ? r.next.z_hat : VectorXd(VectorXd::Zero(n));
                  }), ts);
    files += ", z_hat_next.csv";
  }
  out << "exported trial " << o.iteration << (trial->abandoned ? " (abandoned)" : "") << " to " << o.dir.string() << ": "
      << files << "\n";
  return exit_ok;
}

int run_rollback(const RollbackOptions& o, std::ostream& out, std::ostream& err) {
  Store store(o.store);
  const OpenedJob opened = open_job(store);
  const Job& job = opened.job;
  if (o.out) require_writable_output(*o.out, "--out");
  if (o.to < -1) throw InputError("--to " + std::to_string(o.to) + ": out of range, expected -1 (back to u0) or a recorded trial");
  store.begin();
  try {
    const auto last = store.last_active_trial();
    std::vector<VectorXd> outputs(job.axes.size());
    if (o.to >= 0) {
      const auto t = store.trial_at(o.to);
      if (!t || t->abandoned)
        throw InputError(o.store.string() + ": --to " + std::to_string(o.to) + ": no such active trial, expected -1.." +
                         (last ? std::to_string(last->iteration) : std::string("-1")));
      if (o.out) {
        auto recs = store.load(t->trial, static_cast<int>(job.axes.size()), false);
        for (std::size_t a = 0; a < recs.size(); ++a) outputs[a] = recs[a].output;
      }
    } else if (o.out) {
      for (std::size_t a = 0; a < job.axes.size(); ++a) outputs[a] = make_algorithm(job, job.axes[a])->initial_state().u;
    }
    const int abandoned = store.abandon_after(o.to);
    store.add_event("rollback", "to " + std::to_string(o.to) + ", abandoned " + std::to_string(abandoned) + " trials");
    store.commit();
    if (o.out) write_signals(*o.out, job.axis_names(), outputs, time_step(job));
    out << "rolled back to the state after trial " << o.to << ": " << abandoned
        << " later trials marked abandoned; the next update records trial " << o.to + 1;
    if (o.out) out << "; wrote u_" << o.to + 1 << " to " << o.out->string();
    out << "\n";
    if (abandoned == 0) err << "ilc: note: nothing to abandon, trial " << o.to << " is the last one\n";
    return exit_ok;
  } catch (...) {
    store.rollback_transaction();
    throw;
  }
}

int run_design(const DesignOptions& o, std::ostream& out, std::ostream&) {
  auto check = [](double v, const char* what, bool allow_zero) {
    if (!std::isfinite(v) || v < 0.0 || (!allow_zero && v == 0.0))
      throw InputError(std::string(what) + " " + format_number(v) + ": out of range, expected a variance " +
                       (allow_zero ? ">= 0" : "> 0"));
  };
  check(o.r_n, "--r-n", false);
  if (o.r_delta_d) {
    check(*o.r_delta_d, "--r-delta-d", true);
    const double p = library_call("design", [&] { return ilc::p_infinity(o.r_n, *o.r_delta_d); });
    const double kappa = library_call("design", [&] { return ilc::kappa_infinity(o.r_n, *o.r_delta_d); });
    if (o.json)
      out << "{\"r_n\": " << json_number(o.r_n) << ", \"r_delta_d\": " << json_number(*o.r_delta_d)
          << ", \"p_inf\": " << json_number(p) << ", \"kappa_inf\": " << json_number(kappa) << "}\n";
    else
      out << "p_inf = " << format_number(p) << "\nkappa_inf = " << format_number(kappa) << "\n";
    return exit_ok;
  }
  if (!o.kappa_inf) throw InputError("design: expected --r-delta-d or --kappa-inf");
  const double k = *o.kappa_inf;
  if (!(k > 0.0 && k < 1.0)) throw InputError("--kappa-inf " + format_number(k) + ": out of range, expected a gain in (0, 1)");
  const double r = library_call("design", [&] { return ilc::r_delta_d_for_kappa(o.r_n, k); });
  if (o.json)
    out << "{\"r_n\": " << json_number(o.r_n) << ", \"kappa_inf\": " << json_number(k) << ", \"r_delta_d\": " << json_number(r)
        << "}\n";
  else
    out << "r_delta_d = " << format_number(r) << "\n";
  return exit_ok;
}

bool have_experiment() {
#ifdef ILC_HAVE_ROBOT
  return true;
#else
  return false;
#endif
}

int run_experiment(const ExperimentCommandOptions& o, std::ostream& out, std::ostream& err) {
#ifdef ILC_HAVE_ROBOT
  ilc::robot::ExperimentOptions e;
  e.out_dir = o.out_dir;
  e.robot_model = o.robot_model;
  e.iterations = o.iterations;
  e.seed = o.seed;
  e.paper_models = o.paper_models;
  std::size_t last_len = 0;
  std::mutex progress_mutex;  // the experiment reports from more than one thread
  e.progress = [&](const std::string& msg) {
    std::lock_guard<std::mutex> lock(progress_mutex);
    // One updating line: return to its start, overwrite, blank what is left of the last one.
    err << '\r' << msg;
    if (msg.size() < last_len) err << std::string(last_len - msg.size(), ' ') << '\r' << msg;
    last_len = msg.size();
    err.flush();
  };
  try {
    ilc::robot::run_experiment(e);
  } catch (const ilc::InvalidArgument& ex) {
    if (last_len) err << '\n';
    throw InputError(std::string("experiment: ") + ex.what());
  } catch (const std::exception& ex) {
    if (last_len) err << '\n';
    throw Failure(std::string("experiment: ") + ex.what());
  }
  if (last_len) err << '\n';
  out << "experiment written to " << o.out_dir.string() << "\n";
  return exit_ok;
#else
  (void)o;
  (void)out;
  (void)err;
  throw Failure("this ilc was built without the robot experiment (configure with -DILC_BUILD_ROBOT=ON)");
#endif
}

}  // namespace ilc::app
