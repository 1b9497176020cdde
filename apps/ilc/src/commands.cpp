#include "commands.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <functional>
#include <ilc/axis.hpp>
#include <ilc/design.hpp>
#include <ilc/group.hpp>
#include <ilc/parallel.hpp>
#include <ilc/types.hpp>
#include <ostream>
#include <sstream>
#include <thread>

#include "csv.hpp"
#include "errors.hpp"
#include "files.hpp"
#include "job.hpp"
#include "numbers.hpp"
#include "store.hpp"

namespace ilc::app {
namespace {

using Eigen::VectorXd;
namespace fs = std::filesystem;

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

/// The store file must be creatable (init's --store): checked before anything is written.
void require_creatable(const fs::path& path, const char* option) {
  const auto dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  std::error_code ec;
  if (path.empty()) throw InputError(std::string(option) + " '': empty path, expected a file name");
  if (!fs::is_directory(dir, ec))
    throw InputError(std::string(option) + " " + path.string() + ": directory " + dir.string() +
                     " does not exist, expected an existing directory");
  if (fs::is_directory(path, ec))
    throw InputError(std::string(option) + " " + path.string() +
                     ": is a directory, expected a file name");
  if (::access(dir.c_str(), W_OK) != 0)
    throw InputError(std::string(option) + " " + path.string() + ": directory " + dir.string() +
                     " is not writable");
}

/// The reference files a job names, resolved against the job file's directory.
std::vector<ProtectedFile> job_references(const Job& job, const fs::path& job_file) {
  std::vector<ProtectedFile> refs;
  for (const auto& ax : job.axes) {
    if (!ax.reference) continue;
    fs::path ref = *ax.reference;
    if (ref.is_relative()) ref = job_file.parent_path() / ref;
    refs.push_back({ref, "the reference file of axis " + ax.name});
  }
  return refs;
}

/// SQLite's files beside a store: its rollback journal (kept at zero length between updates,
/// journal_mode=TRUNCATE) and, should the store ever be opened in WAL mode, the log and its
/// index. An output written as the journal is lost: the next command that opens the store takes
/// the non-empty file for a hot journal, finds no journal header in it and deletes it.
std::vector<ProtectedFile> sqlite_sidecars(const fs::path& store) {
  auto beside = [&](const char* suffix) {
    fs::path p = store;
    p += suffix;
    return p;
  };
  return {{beside("-journal"), "the store's rollback journal"},
          {beside("-wal"), "the store's write-ahead log"},
          {beside("-shm"), "the store's shared-memory index"}};
}

/// The files that --out of a command that changes `store` never replaces.
std::vector<ProtectedFile> store_files(const fs::path& store, const StoreLock& lock) {
  std::vector<ProtectedFile> files = {{store, "the store"}, {lock.path(), "the store's lock file"}};
  for (auto& f : sqlite_sidecars(store)) files.push_back(std::move(f));
  return files;
}

std::optional<double> time_step(const Job& job) {
  return job.time_column ? job.sample_time : std::nullopt;
}

/// Runs f(a) for every axis, one thread each, through the library's one thread helper; the
/// first axis's exception (in axis order) is rethrown. f must not write to a shared stream
/// (collect per-axis text and print it after the join).
void for_each_axis_parallel(std::size_t axes, const std::function<void(std::size_t)>& f) {
  ilc::parallel_for(axes, f, static_cast<unsigned>(axes));
}

bool bitwise_equal(const VectorXd& a, const VectorXd& b) {
  return a.size() == b.size() &&
         (a.size() == 0 || std::memcmp(a.data(), b.data(),
                                       static_cast<std::size_t>(a.size()) * sizeof(double)) == 0);
}

std::string opt(const std::optional<double>& v) { return v ? format_number(*v) : std::string("-"); }

const char* kind_name(TrialKind kind) {
  switch (kind) {
    case TrialKind::nominal:
      return "nominal";
    case TrialKind::adjoint:
      return "adjoint";
    case TrialKind::ordinary:
      break;
  }
  return "ordinary";
}

/// "RSS 120 MB (anon 90, file 30), peak 150 MB" from /proc/self/status, for ILC_TIMING.
std::string memory_now() {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return "memory unknown";
  long hwm = 0, rss = 0, anon = 0, file = 0;
  char line[256];
  while (std::fgets(line, sizeof line, f)) {
    std::sscanf(line, "VmHWM: %ld", &hwm);
    std::sscanf(line, "VmRSS: %ld", &rss);
    std::sscanf(line, "RssAnon: %ld", &anon);
    std::sscanf(line, "RssFile: %ld", &file);
  }
  std::fclose(f);
  char buf[128];
  std::snprintf(buf, sizeof buf, "RSS %ld MB (anon %ld, file %ld), peak %ld MB", rss / 1024,
                anon / 1024, file / 1024, hwm / 1024);
  return buf;
}

/// Phase timings on stderr when ILC_TIMING is set (for scripts/bench-update.sh), each with the
/// memory in use after it.
class PhaseTimer {
 public:
  explicit PhaseTimer(std::ostream& err) : err_(err), on_(std::getenv("ILC_TIMING") != nullptr) {}
  bool on() const { return on_; }
  void operator()(const char* phase) {
    if (!on_) return;
    const auto now = std::chrono::steady_clock::now();
    err_ << "ilc: timing: " << phase << " " << std::chrono::duration<double>(now - last_).count()
         << " s (" << memory_now() << ")\n";
    last_ = now;
  }

 private:
  std::ostream& err_;
  bool on_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

/// The first sample of v that is not finite, or -1. One vectorised pass decides (0 v_t is NaN
/// exactly when v_t is not finite); only a failing signal is scanned for the sample.
Eigen::Index first_non_finite(const VectorXd& v) {
  if (!std::isnan((v.array() * 0.0).sum())) return -1;
  for (Eigen::Index t = 0; t < v.size(); ++t)
    if (!std::isfinite(v[t])) return t;
  return -1;
}

/// The trials whose signals are kept, as "trials 3, 4, 5" (or "no trial").
std::string reachable_text(Store& store) {
  std::string list;
  for (const auto& t : store.trials())
    if (!t.abandoned && !t.pruned) list += (list.empty() ? "" : ", ") + std::to_string(t.iteration);
  return list.empty() ? "no trial" : "trials " + list;
}

std::string format_megabytes(std::uintmax_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f MB", static_cast<double>(bytes) / 1e6);
  return buf;
}

// ---- update: read inputs / learn one axis / persist / print ------------------------------

/// Everything `update` reads from files, checked before the store is touched.
struct UpdateInputs {
  OutputFile out;
  std::vector<VectorXd> measured;  ///< y_k per axis, raw as in --measured (not z = y - r)
  std::vector<VectorXd> applied;   ///< --applied per axis; empty when not given
  std::uint64_t hash = 0;          ///< of `measured`, for duplicate detection
};

UpdateInputs read_update_inputs(const UpdateOptions& o, const Job& job, const Store& store,
                                const StoreLock& lock) {
  std::vector<ProtectedFile> protect = store_files(store.path(), lock);
  protect.push_back({o.measured, "the measured file (--measured)"});
  if (o.applied) protect.push_back({*o.applied, "the applied-input file (--applied)"});
  for (auto& r : job_references(job, job.source)) protect.push_back(std::move(r));
  UpdateInputs in{check_output(o.out, "--out", protect), {}, {}, 0};
  const auto names = job.axis_names();
  in.measured = read_signals(o.measured, names, job.samples);
  if (o.applied) in.applied = read_signals(*o.applied, names, job.samples);
  in.hash = hash_signals(in.measured);
  return in;
}

/// A submission whose measured data equal those of a recorded trial.
struct Duplicate {
  TrialInfo trial;
  std::vector<AxisRecord> records;  ///< with signals
};

/// Whether the measured data are those of the last active trial (hash, then bit for bit): the
/// same submission again, whose u_{k+1} is written again. Data of an earlier trial are refused
/// by the caller through Store::find_measured.
std::optional<Duplicate> find_duplicate(Store& store, const std::optional<TrialInfo>& last,
                                        const UpdateInputs& in, std::size_t axes) {
  if (!last || last->measured_hash != in.hash) return std::nullopt;
  auto prev = store.load(last->trial, static_cast<int>(axes), true);
  for (std::size_t a = 0; a < axes; ++a)
    if (!bitwise_equal(prev[a].measured, in.measured[a])) return std::nullopt;
  return Duplicate{*last, std::move(prev)};
}

/// What learning one axis from one trial produced.
struct AxisOutcome {
  AxisRecord record;
  std::string clip_note;  ///< empty unless u_{k+1} was clipped
  std::string timing;     ///< ILC_TIMING line, printed after the join
};

/// Nothing non-finite is ever recorded or sent to a machine: the Failure that says so for axis
/// `name` (learned alone, or in `group` when that is not empty).
[[noreturn]] void not_finite_failure(const std::string& name, const std::string& group,
                                     const VectorXd& measured, const std::string& measured_name,
                                     const std::string& what, const std::string& value) {
  Eigen::Index at = 0;
  const double largest = measured.size() ? measured.cwiseAbs().maxCoeff(&at) : 0.0;
  throw Failure("axis " + name + (group.empty() ? "" : " (group " + group + ")") +
                ": the learning step gave a non-finite " + what + " (" + value +
                "): the measured data (largest |y| " + format_number(largest) + " at sample " +
                std::to_string(at) + " of " + measured_name +
                ") or the model make the step overflow; nothing recorded, the output " +
                "file is unchanged");
}

/// Checks that the report, u_{k+1} (as computed and after the limits) and the next state of an
/// axis are finite; `fail(what, value)` reports the first that is not.
template <class Fail>
void check_finite_result(const ilc::TrialReport& report, const ilc::LearningState& next,
                         const VectorXd& output, Fail&& fail) {
  auto check_vector = [&](const VectorXd& v, const std::string& what) {
    const Eigen::Index t = first_non_finite(v);
    if (t >= 0) fail(what + " at sample " + std::to_string(t), format_number(v[t]));
  };
  auto check_value = [&](const std::optional<double>& v, const std::string& what) {
    if (v && !std::isfinite(*v)) fail(what, format_number(*v));
  };
  const std::string k1 = std::to_string(report.iteration + 1);
  check_value(report.kappa, "kappa_k");
  check_value(report.p, "p_k");
  check_value(report.r_delta, "r_delta_k");
  check_value(report.norm_inf, "|z|_inf");
  check_value(report.norm_2, "|z|_2");
  check_vector(next.u, "u_" + k1);
  check_vector(output, "u_" + k1 + " after the limits");
  check_vector(next.z_hat, "z_hat_" + k1);
  check_value(next.p, "p_" + k1);
  if (next.P.size() && !next.P.allFinite())
    fail("covariance P_" + k1, std::string("not all entries finite"));
}

/// "axis a: u_5 changes by more than du_max 0.1 at 3 samples (largest |u| ..., ...)".
std::string clip_note(const AxisSpec& ax, const ilc::ClipReport& c, const std::string& next) {
  std::ostringstream s;
  s << "axis " << ax.name << ": u_" << next;
  if (c.du_clipped)
    s << " changes by more than du_max " << format_number(*ax.du_max) << " at " << c.du_clipped
      << " samples";
  if (c.du_clipped && c.u_clipped) s << " and";
  if (c.u_clipped)
    s << " exceeds u_max " << format_number(*ax.u_max) << " at " << c.u_clipped << " samples";
  s << " (largest |u| " << format_number(c.largest_u) << ", largest change "
    << format_number(c.largest_change) << ")";
  return s.str();
}

/// Learns one axis from trial k through the library's ilc::AxisLearner (z = y - r, the
/// applied-input decision, the step, the input limits, the divergence watchdog), then checks
/// that u_{k+1} and the next state are finite. Pure: reads and writes no file and no stream.
/// `previous` is the record of trial k-1 (null for trial 0), whose state is moved from (its
/// output too when there is no --applied); `applied` the user's --applied column (null: the
/// input ilc wrote last). `workspace` is reused from axis to axis.
///
/// Model-free axes (docs/cli.md, "model_free: the adjoint trial"): the watchdog judges the
/// nominal trials only, each against the nominal trial before it (`watch_norm_2`, the |z|_2 of
/// the nominal trial of the pair that `previous` completed); the adjoint trial's error is
/// perturbed on purpose, recorded but not judged. The adjoint input written after a nominal
/// trial is refused when the limits would clip it: a clipped adjoint trial does not measure
/// G^T e_k.
AxisOutcome learn_axis(const Job& job, const AxisSpec& ax, AxisRecord* previous, VectorXd measured,
                       const VectorXd* applied, const VectorXd& reference,
                       const std::string& measured_name, bool timing, bool applied_by_reference,
                       ilc::AxisWorkspace& workspace,
                       std::optional<double> watch_norm_2 = std::nullopt) {
  const auto t0 = std::chrono::steady_clock::now();
  const bool model_free = ax.algorithm == AlgorithmKind::model_free;
  const bool adjoint_trial = model_free && previous && previous->next.nominal_u.size() > 0;
  ilc::AxisLearner::Options options;
  if (reference.size()) options.reference = reference;
  options.limits.u_max = ax.u_max;
  options.limits.du_max = ax.du_max;
  options.watchdog.after = ax.diverge_after;
  options.watchdog.policy = adjoint_trial ? ilc::WatchdogPolicy::warn : ax.diverge_policy;
  const ilc::AxisLearner learner(make_algorithm(job, ax), std::move(options));
  const auto t1 = std::chrono::steady_clock::now();

  // The axis's state as the store holds it: the learning state, the output sent (the default
  // applied input) and the watchdog's memory. Trial 0 starts from the algorithm's initial
  // state; no initial state is computed to be thrown away (24 MB and a control pass at 10^6).
  ilc::AxisState state = previous ? ilc::AxisState{} : learner.initial_state();
  if (previous) {
    // Moved, not copied: 24 MB an axis at n = 10^6 that need no fresh pages.
    state.learning = std::move(previous->next);
    state.output = applied ? previous->output : std::move(previous->output);
    state.watchdog.growth = previous->growth;
    state.watchdog.last_norm_2 = watch_norm_2.value_or(previous->report.norm_2);
  }
  library_call(job.source + ": axis " + ax.name, [&] {
    learner.validate(state);
    return 0;
  });
  AxisOutcome result;
  AxisRecord& r = result.record;
  r.measured = std::move(measured);
  // Nothing non-finite is ever recorded or sent to a machine.
  auto not_finite = [&](const std::string& what, const std::string& value) {
    not_finite_failure(ax.name, "", r.measured, measured_name, what, value);
  };
  // --measured is the raw y_k; the learner forms z_k = y_k - r. The inputs are finite and of
  // n samples (read_signals) and the state is valid (above), so an InvalidArgument from the
  // update is a value that overflowed inside the step.
  std::optional<ilc::AxisUpdate> updated;
  try {
    updated = learner.update(state, r.measured, applied, workspace);
  } catch (const ilc::InvalidArgument& e) {
    not_finite("intermediate value", e.what());
  }
  const ilc::AxisUpdate& update = *updated;
  if (!update.committed)
    throw Failure("axis " + ax.name + ": |z|_2 has grown for " +
                  std::to_string(update.watchdog.growth_count) + " consecutive trials (now " +
                  format_number(update.report.norm_2) +
                  "); refused under diverge_policy: refuse, nothing recorded, the output file is "
                  "unchanged (rollback to an earlier trial, or change the job)");
  if (timing) {
    const auto t2 = std::chrono::steady_clock::now();
    std::ostringstream s;
    s << "ilc: timing:   axis " << ax.name << ": design "
      << std::chrono::duration<double>(t1 - t0).count() << " s, step "
      << std::chrono::duration<double>(t2 - t1).count() << " s\n";
    result.timing = s.str();
  }

  const std::string next = std::to_string(update.report.iteration + 1);
  check_finite_result(update.report, state.learning, update.output, not_finite);

  r.report = update.report;
  // The committed update swapped the input sent in trial k (the default applied input) into
  // the workspace and u_{k+1} after the limits (update.output) into state.output.
  // Without --applied the store keeps a reference to the output ilc wrote last instead of a
  // copy (applied_by_reference); that vector then stays in the workspace, whose next axis
  // reuses its memory, instead of riding along in the record.
  if (applied)
    r.applied = *applied;
  else if (!applied_by_reference)
    r.applied = std::move(workspace.output);
  r.output = std::move(state.output);
  r.clipped = update.clip.clipped();
  r.growth = update.watchdog.growth_count;
  r.diverging = update.watchdog.diverging;
  if (adjoint_trial) {  // not judged: the watchdog's memory stays that of the nominal trial
    r.growth = previous->growth;
    r.diverging = false;
  }
  r.next = std::move(state.learning);
  if (model_free && !adjoint_trial && r.clipped) {
    const ilc::ClipReport& c = update.clip;
    throw Failure("axis " + ax.name + ": the adjoint input u_" +
                  std::to_string(update.report.iteration) + " + alpha rev(e_" +
                  std::to_string(update.report.iteration) + ") would be clipped (largest |u| " +
                  format_number(c.largest_u) + ", largest change " +
                  format_number(c.largest_change) +
                  "); refused, nothing recorded, the output file is unchanged: the adjoint trial "
                  "must apply it unchanged to measure G^T e (expected alpha small enough for "
                  "u_max / du_max: a new store with a smaller alpha)");
  }
  if (r.clipped) result.clip_note = clip_note(ax, update.clip, next);
  return result;
}

/// The axes of a group in job order; the group is learned when its first axis is met.
std::size_t first_axis(const GroupSpec& group) {
  return static_cast<std::size_t>(*std::min_element(group.axes.begin(), group.axes.end()));
}

/// u_0 of every axis, as the algorithms give it (a group's sliced per axis).
std::vector<VectorXd> initial_inputs(const Job& job) {
  std::vector<VectorXd> u0(job.axes.size());
  for_each_axis_parallel(job.axes.size(), [&](std::size_t a) {
    if (job.group_of(a)) return;
    u0[a] = make_algorithm(job, job.axes[a])->initial_state().u;
  });
  const Eigen::Index n = job.samples;
  for (const GroupSpec& group : job.groups) {
    const VectorXd u = make_group_algorithm(job, group)->initial_state().u;
    for (std::size_t j = 0; j < group.axes.size(); ++j)
      u0[static_cast<std::size_t>(group.axes[j])] = u.segment(static_cast<Eigen::Index>(j) * n, n);
  }
  return u0;
}

/// Learns a group of coupled axes from trial k through ilc::GroupLearner, as learn_axis does an
/// axis: the store's per-axis records of trial k-1 (`current`, null for trial 0) are joined
/// into the group's state, the stacked update runs (the limits and the watchdog per axis), and
/// the state is split back into one record per axis in outcomes[axis]. A watchdog that refuses
/// refuses the whole group. Pure: reads and writes no file and no stream.
void learn_group(const Job& job, const GroupSpec& group, std::vector<AxisRecord>* current,
                 std::vector<VectorXd>& measured, const std::vector<VectorXd>* applied,
                 const std::vector<VectorXd>& references, const std::string& measured_name,
                 bool timing, bool applied_by_reference, std::vector<AxisOutcome>& outcomes) {
  const auto t0 = std::chrono::steady_clock::now();
  const Eigen::Index n = job.samples;
  const std::size_t m = group.axes.size();
  auto axis_of = [&](std::size_t j) { return static_cast<std::size_t>(group.axes[j]); };
  auto stacked = [&](const std::vector<VectorXd>& per_axis) {
    VectorXd v(static_cast<Eigen::Index>(m) * n);
    for (std::size_t j = 0; j < m; ++j)
      v.segment(static_cast<Eigen::Index>(j) * n, n) = per_axis[axis_of(j)];
    return v;
  };
  ilc::GroupLearner::Options options;
  bool any_reference = false;
  for (std::size_t j = 0; j < m; ++j)
    any_reference = any_reference || references[axis_of(j)].size();
  if (any_reference) {  // an axis without one has r = 0 (z = y)
    VectorXd r = VectorXd::Zero(static_cast<Eigen::Index>(m) * n);
    for (std::size_t j = 0; j < m; ++j)
      if (references[axis_of(j)].size())
        r.segment(static_cast<Eigen::Index>(j) * n, n) = references[axis_of(j)];
    options.reference = std::move(r);
  }
  for (std::size_t j = 0; j < m; ++j) {
    const AxisSpec& ax = job.axes[axis_of(j)];
    options.limits.push_back(ilc::InputLimits{ax.u_max, ax.du_max});
    ilc::WatchdogOptions w;
    w.after = ax.diverge_after;
    w.policy = ax.diverge_policy;
    options.watchdog.push_back(w);
  }
  const std::string context = job.source + ": group " + group.name;
  const ilc::GroupLearner learner = library_call(context, [&] {
    return ilc::GroupLearner(make_group_algorithm(job, group), static_cast<int>(m),
                             std::move(options));
  });
  const auto t1 = std::chrono::steady_clock::now();

  // The group's state from its axes' records (moved, not copied), or the initial state.
  ilc::GroupState state;
  if (current) {
    std::vector<ilc::AxisState> per_axis(m);
    for (std::size_t j = 0; j < m; ++j) {
      AxisRecord& prev = (*current)[axis_of(j)];
      per_axis[j].learning = std::move(prev.next);
      per_axis[j].output = applied ? prev.output : std::move(prev.output);
      per_axis[j].watchdog.growth = prev.growth;
      per_axis[j].watchdog.last_norm_2 = prev.report.norm_2;
    }
    state = library_call(context, [&] { return learner.join(per_axis); });
  } else {
    state = learner.initial_state();
  }
  library_call(context, [&] {
    learner.validate(state);
    return 0;
  });
  // The input sent in trial k (the default applied input), kept for the record when it is not
  // stored by reference to the previous trial's output.
  const VectorXd sent = applied || applied_by_reference ? VectorXd() : state.output;
  const VectorXd y = stacked(measured);
  const VectorXd applied_stacked = applied ? stacked(*applied) : VectorXd();
  // A non-finite value on any axis of a coupled group may come from any axis's data: the
  // message points at the largest |y| of the group.
  auto not_finite = [&](const std::string& axis, const std::string& what,
                        const std::string& value) {
    std::size_t worst = 0;
    double largest = -1.0;
    for (std::size_t j = 0; j < m; ++j) {
      const VectorXd& v = measured[axis_of(j)];
      const double l = v.size() ? v.cwiseAbs().maxCoeff() : 0.0;
      if (l > largest) largest = l, worst = j;
    }
    not_finite_failure(axis, group.name, measured[axis_of(worst)],
                       measured_name + ", axis " + job.axes[axis_of(worst)].name, what, value);
  };
  std::optional<ilc::GroupUpdate> updated;
  try {
    updated = learner.update(state, y, applied ? &applied_stacked : nullptr);
  } catch (const ilc::InvalidArgument& e) {
    not_finite(job.axes[axis_of(0)].name, "intermediate value", e.what());
  }
  const ilc::GroupUpdate& update = *updated;
  if (!update.committed) {
    std::string axes;
    for (std::size_t j = 0; j < m; ++j)
      if (update.watchdog[j].refuse)
        axes += (axes.empty() ? "" : "; ") + std::string("axis ") + job.axes[axis_of(j)].name +
                ": |z|_2 has grown for " + std::to_string(update.watchdog[j].growth_count) +
                " consecutive trials (now " + format_number(update.axes[j].norm_2) + ")";
    throw Failure("group " + group.name + ": " + axes +
                  "; refused under diverge_policy: refuse, the whole group's update with it, "
                  "nothing recorded, the output file is unchanged (rollback to an earlier trial, "
                  "or change the job)");
  }
  if (timing) {
    const auto t2 = std::chrono::steady_clock::now();
    std::ostringstream s;
    s << "ilc: timing:   group " << group.name << ": design "
      << std::chrono::duration<double>(t1 - t0).count() << " s, step "
      << std::chrono::duration<double>(t2 - t1).count() << " s\n";
    outcomes[first_axis(group)].timing = s.str();
  }
  std::vector<ilc::AxisState> split = library_call(context, [&] { return learner.split(state); });
  const std::string next = std::to_string(update.report.iteration + 1);
  for (std::size_t j = 0; j < m; ++j)
    check_finite_result(update.axes[j], split[j].learning, split[j].output,
                        [&](const std::string& what, const std::string& value) {
                          not_finite(job.axes[axis_of(j)].name, what, value);
                        });
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t a = axis_of(j);
    const AxisSpec& ax = job.axes[a];
    AxisRecord& r = outcomes[a].record;
    r.measured = std::move(measured[a]);
    r.report = update.axes[j];
    if (applied)
      r.applied = (*applied)[a];
    else if (!applied_by_reference)
      r.applied = sent.segment(static_cast<Eigen::Index>(j) * n, n);
    r.output = std::move(split[j].output);
    r.clipped = update.clip[j].clipped();
    r.growth = update.watchdog[j].growth_count;
    r.diverging = update.watchdog[j].diverging;
    r.next = std::move(split[j].learning);
    if (r.clipped) outcomes[a].clip_note = clip_note(ax, update.clip[j], next);
  }
}

void print_update(const UpdateOptions& o, const Job& job, const std::vector<AxisOutcome>& outcomes,
                  long k, bool forced, std::ostream& out, std::ostream& err) {
  for (std::size_t a = 0; a < outcomes.size(); ++a) {
    const auto& r = outcomes[a].record;
    if (!outcomes[a].clip_note.empty())
      err << "ilc: warning: clipped: " << outcomes[a].clip_note << "\n";
    if (r.diverging)
      err << "ilc: warning: axis " << job.axes[a].name << ": |z|_2 has grown for " << r.growth
          << " consecutive trials (now " << format_number(r.report.norm_2)
          << "); learning may be diverging\n";
  }
  const AxisRecord& first = outcomes.front().record;
  if (first.report.adjoint_trial)
    out << "recorded the adjoint trial of trial " << k << (forced ? " (forced)" : "")
        << "; wrote u_" << k + 1 << " to " << o.out.string() << "\n";
  else if (first.next.nominal_u.size())
    out << "recorded trial " << k << " (nominal)" << (forced ? " (forced)" : "")
        << "; wrote the adjoint input u_" << k << " + alpha rev(e_" << k << ") to "
        << o.out.string() << ": apply it as the adjoint trial of trial " << k
        << ", then give its log to the next update\n";
  else
    out << "recorded trial " << k << (forced ? " (forced)" : "") << "; wrote u_" << k + 1 << " to "
        << o.out.string() << "\n";
  for (std::size_t a = 0; a < outcomes.size(); ++a) {
    const auto& r = outcomes[a].record.report;
    out << "  " << job.axes[a].name << ": kappa " << opt(r.kappa) << ", p " << opt(r.p)
        << ", r_delta " << opt(r.r_delta) << ", |z|_inf " << format_number(r.norm_inf) << ", |z|_2 "
        << format_number(r.norm_2);
    if (r.solver_iterations)
      out << "; QP iterations " << *r.solver_iterations << ", KKT residual "
          << opt(r.solver_residual) << ", active bounds " << r.active_constraints.value_or(0);
    out << "\n";
  }
}

/// Model-free axes after a complete pair (the last record is an adjoint trial): the |z|_2 of the
/// nominal trial of that pair, the record before it among the active trials, for the
/// watchdog. nullopt for every other axis and state.
std::vector<std::optional<double>> model_free_watch(Store& store, std::size_t axes,
                                                    const std::optional<TrialInfo>& last,
                                                    const std::vector<AxisRecord>& current) {
  std::vector<std::optional<double>> out(axes);
  if (!last || current.empty() || !current.front().report.adjoint_trial) return out;
  std::optional<TrialInfo> nominal;
  for (const auto& t : store.trials()) {
    if (t.trial >= last->trial) break;
    if (!t.abandoned) nominal = t;
  }
  if (!nominal || nominal->iteration != last->iteration)
    throw Failure(store.path() + ": the store is damaged: the adjoint trial of trial " +
                  std::to_string(last->iteration) + " (record " + std::to_string(last->trial) +
                  ") has no nominal trial before it");
  // From the summary rows, which `ilc prune` keeps (the nominal trial's signals may be gone).
  for (const HistoryRow& h : store.history())
    if (h.trial.trial == nominal->trial && h.axis >= 0 && static_cast<std::size_t>(h.axis) < axes &&
        current[static_cast<std::size_t>(h.axis)].report.adjoint_trial)
      out[static_cast<std::size_t>(h.axis)] = h.norm_2;
  return out;
}

/// A model-free axis waiting for its adjoint trial takes only the adjoint input it was given:
/// --applied must equal it bit for bit. Equal to the nominal trial's input instead, the log is
/// most likely that of a nominal trial run again, and the message says so.
void check_adjoint_applied(const fs::path& file, const Job& job, const TrialInfo& last,
                           const std::vector<AxisRecord>& current,
                           const std::vector<VectorXd>& applied) {
  for (std::size_t a = 0; a < current.size(); ++a) {
    const AxisRecord& r = current[a];
    if (r.next.nominal_u.size() == 0 || bitwise_equal(applied[a], r.output)) continue;
    const std::string k = std::to_string(last.iteration);
    if (bitwise_equal(applied[a], r.next.nominal_u))
      throw InputError(file.string() + ": axis " + job.axes[a].name + ": is the input u_" + k +
                       " of the nominal trial " + k +
                       ", expected the adjoint input written after it (u_" + k + " + alpha rev(e_" +
                       k +
                       ")): these look like the logs of a nominal trial, and the next update "
                       "takes the adjoint trial of trial " +
                       k + "; nothing recorded");
    throw InputError(file.string() + ": axis " + job.axes[a].name +
                     ": differs from the adjoint input written after trial " + k +
                     ", expected it unchanged (an edited adjoint input does not measure G^T e_" +
                     k + "; rollback --to " + std::to_string(last.iteration - 1) +
                     " to run trial " + k + " again); nothing recorded");
  }
}

/// An output file prepared on a thread of its own (prepare_signals: formatted, written and
/// fsync'ed beside the target, not yet in place) while the caller does other work; commit()
/// waits for it and puts it in place. Destroyed without commit(), it waits for the thread and
/// leaves the output as it was.
class PreparedOutput {
 public:
  PreparedOutput(const OutputFile& out, const std::vector<std::string>& names,
                 const ColumnRefs& columns, std::optional<double> sample_time)
      : PreparedOutput(out.target, signal_format(out.given), names, columns, sample_time) {}
  PreparedOutput(std::filesystem::path path, SignalFormat format,
                 const std::vector<std::string>& names, const ColumnRefs& columns,
                 std::optional<double> sample_time)
      : thread_([this, path = std::move(path), format, &names, columns, sample_time] {
          try {
            file_ = prepare_signals(path, format, names, columns, sample_time);
          } catch (...) {
            error_ = std::current_exception();
          }
          ready_ = std::chrono::steady_clock::now();
        }) {}
  ~PreparedOutput() {
    if (thread_.joinable()) thread_.join();
  }
  PreparedOutput(const PreparedOutput&) = delete;
  PreparedOutput& operator=(const PreparedOutput&) = delete;
  void commit() {
    const auto join = std::chrono::steady_clock::now();
    thread_.join();
    if (error_) std::rethrow_exception(error_);
    waited_ = std::max(0.0, std::chrono::duration<double>(ready_ - join).count());
    file_->commit();
  }
  /// For ILC_TIMING: from the start of the thread to the file written and fsync'ed, and how
  /// long commit() waited for that.
  double prepared_after() const { return std::chrono::duration<double>(ready_ - start_).count(); }
  double waited() const { return waited_; }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now(), ready_;
  double waited_ = 0.0;
  std::unique_ptr<AtomicFileWriter> file_;
  std::exception_ptr error_;
  std::thread thread_;  // last: starts after the members it sets exist
};

/// Opens a store for writing; a schema-2 store is migrated (the crash tests kill it just
/// before the migration's commit: ILC_FAULT=before-migration-commit).
Store open_for_writing(const fs::path& path) {
  return Store(path, Store::Access::read_write, [] { ILC_FAULT_POINT("before-migration-commit"); });
}

/// The lock of a store that exists (a missing store is reported by Store's constructor, with
/// no lock file left behind).
void lock_if_it_exists(std::optional<StoreLock>& lock, const fs::path& store, std::ostream& err) {
  std::error_code ec;
  if (fs::exists(store, ec)) lock.emplace(store, err);
}

}  // namespace

int run_init(const InitOptions& o, std::ostream& out, std::ostream& err) {
  const std::string text = read_file(o.job);
  require_creatable(o.store, "--store");
  const Job job = parse_job(text, o.job.string());
  const auto names = job.axis_names();
  const Eigen::Index n = job.samples;
  std::vector<ProtectedFile> protect = {{o.store, "the store (--store)"}, {o.job, "the job file"}};
  for (auto& r : job_references(job, o.job)) protect.push_back(std::move(r));
  fs::path lock_name = o.store;
  lock_name += ".lock";
  protect.push_back({lock_name, "the store's lock file"});
  for (auto& f : sqlite_sidecars(o.store)) protect.push_back(std::move(f));
  const OutputFile output = check_output(o.out, "--out", protect);
  for (const auto& w : job.warnings) err << "ilc: warning: " << escape_for_message(w) << "\n";

  // References, relative to the job file.
  std::vector<VectorXd> references(job.axes.size());
  const auto base = o.job.parent_path();
  for (std::size_t a = 0; a < job.axes.size(); ++a) {
    const AxisSpec& ax = job.axes[a];
    if (!ax.reference) continue;
    fs::path ref = *ax.reference;
    if (ref.is_relative()) ref = base / ref;
    std::vector<VectorXd> cols;
    try {
      cols = read_signals(ref, names, n, false);
    } catch (const InputError& e) {
      throw InputError(std::string(e.what()) + " (reference of axis " + ax.name + ", " +
                       job.source + ":" + std::to_string(ax.key_lines.at("reference")) + ")");
    }
    if (cols[a].size() == 0)
      throw InputError(ref.string() + ":1:1: missing column '" + ax.name + "' for axis " + ax.name +
                       ", expected the header to name it (reference given at " + job.source + ":" +
                       std::to_string(ax.key_lines.at("reference")) + ")");
    references[a] = std::move(cols[a]);
  }

  // Build every algorithm once: the library validates the design.
  std::vector<std::string> algorithms;
  for (const auto& ax : job.axes) algorithms.emplace_back(to_string(ax.algorithm));
  const std::vector<VectorXd> u0 = initial_inputs(job);

  // From here to u0 in place, no other init, update or rollback of this store runs.
  const StoreLock lock(o.store, err);
  // The store exists already: with this very job and no trial yet, write u_0 again (the
  // recovery when init was killed before its output was complete); otherwise refuse.
  std::error_code ec;
  if (fs::exists(o.store, ec)) {
    Store store(o.store);
    if (store.job_yaml() != text)
      throw InputError(
          o.store.string() +
          ": the store exists already and holds another job, expected a new store file");
    if (store.last_active_trial() || !store.trials().empty())
      throw InputError(
          o.store.string() +
          ": the store exists already and has trials recorded, expected a new store file");
    write_signals(output, names, u0, time_step(job));
    err << "ilc: note: " << o.store.string()
        << " was initialised with this job already; wrote u0 to " << o.out.string() << " again\n";
    return exit_ok;
  }
  Store::create(o.store, text, o.job.string(), names, algorithms, references, n);
  write_signals(output, names, u0, time_step(job));
  out << "initialised " << o.store.string() << ": " << job.axes.size() << " axes, " << n
      << " samples; wrote u0 to " << o.out.string() << "\n";
  return exit_ok;
}

int run_update(const UpdateOptions& o, std::ostream& out, std::ostream& err) {
  PhaseTimer timer(err);
  // From loading the state to u_{k+1} in place, no other init, update or rollback of this
  // store runs: the output always holds the u_{k+1} of the last recorded trial.
  std::optional<StoreLock> lock;
  lock_if_it_exists(lock, o.store, err);
  Store store = open_for_writing(o.store);
  if (!lock) lock.emplace(o.store, err);
  const OpenedJob opened = open_job(store);
  timer("open store and job");
  const Job& job = opened.job;
  const auto names = job.axis_names();
  const std::size_t axes = job.axes.size();

  // All input is read and checked before the store is touched.
  UpdateInputs in = read_update_inputs(o, job, store, *lock);
  timer("read the input files");

  store.begin();
  try {
    const auto last = store.last_active_trial();

    // The measured data of a recorded trial, submitted again: write its u_{k+1} again.
    if (!o.force) {
      if (auto dup = find_duplicate(store, last, in, axes)) {
        store.rollback_transaction();
        if (o.applied)
          for (std::size_t a = 0; a < axes; ++a)
            if (!bitwise_equal(dup->records[a].applied, in.applied[a]))
              throw InputError(o.applied->string() + ": axis " + names[a] +
                               ": differs from the input recorded for trial " +
                               std::to_string(dup->trial.iteration) + ", whose measured data " +
                               o.measured.string() +
                               " holds; nothing written, expected the same --applied (or --force "
                               "to record a new "
                               "trial, or rollback --to " +
                               std::to_string(dup->trial.iteration - 1) + " and update again)");
        std::vector<VectorXd> outputs;
        for (auto& r : dup->records) outputs.push_back(std::move(r.output));
        write_signals(in.out, names, outputs, time_step(job));
        const AxisRecord& d = dup->records.front();
        err << "ilc: note: " << o.measured.string() << " holds the measured data of "
            << (d.report.adjoint_trial ? "the adjoint trial of " : "") << "trial "
            << dup->trial.iteration << (d.next.nominal_u.size() ? " (nominal)" : "")
            << ", recorded already; wrote its "
            << (d.next.nominal_u.size() ? "adjoint input"
                                        : "u_" + std::to_string(dup->trial.iteration + 1))
            << " to " << o.out.string() << " again (use --force to record it as a new trial)\n";
        return exit_ok;
      }
    }

    // The measured data of an earlier trial: a mistake, not a new trial.
    if (const auto same = o.force ? std::nullopt : store.find_measured(in.hash, in.measured))
      throw InputError(o.measured.string() + ": the measured data equal those of trial " +
                       std::to_string(same->iteration) + " (recorded " + same->recorded_at +
                       "), expected the data of a new trial (use --force to record them anyway)");

    // The measured signals are the trial's first rows: their 24 MB (at 10^6 x 3) go to the
    // disk while the state is loaded and the learning step runs, instead of in the commit.
    store.record_measured(in.measured);
    timer("store writes (measured)");
    // The state's rows now, each axis's signals just before it learns: at n = 10^6 they are
    // 24 MB an axis, read into the memory that the axis before it gave back.
    std::vector<AxisRecord> current;
    if (last) current = store.load_rows(last->trial, static_cast<int>(axes));
    auto load_state = [&](std::size_t a) {
      if (last && current[a].state_pending)
        store.load_state(*last, static_cast<int>(a), current[a]);
    };
    const std::vector<std::optional<double>> watch = model_free_watch(store, axes, last, current);
    if (o.applied && last) {  // checked against every axis's state before any axis learns
      for (std::size_t a = 0; a < axes; ++a) load_state(a);
      check_adjoint_applied(*o.applied, job, *last, current, in.applied);
    }
    timer("load state (the rows; the signals of each axis as it is learned)");

    std::vector<AxisOutcome> outcomes(axes);
    const std::string measured_name = o.measured.string();
    // One axis after the other, with one workspace for all: at n = 10^6 a step is ~25 ms of
    // arithmetic, while the ~90 MB of a fresh workspace (and its page faults) per parallel
    // axis cost as much and would double the peak memory.
    // Each axis's signals go into the transaction as soon as it is learned, so that their
    // bytes reach the disk while the next axes learn; those of the axis (or group) learned last
    // are written by record() while the output is formatted. The usual case: the machine
    // applied what ilc wrote after the last trial, and the store keeps a reference to that
    // output instead of a second copy (schema 3).
    std::size_t learned_last = 0;
    for (std::size_t a = 0; a < axes; ++a)
      if (const auto g = job.group_of(a); !g || a == first_axis(job.groups[*g])) learned_last = a;
    auto write_ahead = [&](std::size_t b, bool now) {
      AxisRecord& r = outcomes[b].record;
      if (last && (!o.applied || bitwise_equal(r.applied, current[b].output)))
        r.applied_from = last->trial;
      if (!now) return;
      store.record_signals(b, r);
      // Written: their memory goes to the axes learned next (record() needs only the output
      // and the scalars of an axis written ahead).
      r.measured = VectorXd();
      r.applied = VectorXd();
      r.next.u = VectorXd();
      r.next.z_hat = VectorXd();
    };
    ilc::AxisWorkspace workspace;
    for (std::size_t a = 0; a < axes; ++a) {
      if (const auto g = job.group_of(a)) {  // a group is learned when its first axis is met
        if (a == first_axis(job.groups[*g])) {
          for (const int b : job.groups[*g].axes) load_state(static_cast<std::size_t>(b));
          learn_group(job, job.groups[*g], last ? &current : nullptr, in.measured,
                      o.applied ? &in.applied : nullptr, opened.references, measured_name,
                      timer.on(), last && !o.applied, outcomes);
          for (const int b : job.groups[*g].axes)
            write_ahead(static_cast<std::size_t>(b), a != learned_last);
        }
        continue;
      }
      load_state(a);
      outcomes[a] =
          learn_axis(job, job.axes[a], last ? &current[a] : nullptr, std::move(in.measured[a]),
                     o.applied ? &in.applied[a] : nullptr, opened.references[a], measured_name,
                     timer.on(), last && !o.applied, workspace, watch[a]);
      write_ahead(a, a != learned_last);
    }
    // The workspace (about 56 MB at n = 10^6) is given back before the store writes and the
    // output: their memory reuses it instead of adding to the peak.
    workspace = ilc::AxisWorkspace{};
    for (const auto& oc : outcomes) err << oc.timing;
    timer("learning step and its signals' store writes (all axes)");

    std::string refused;
    for (const auto& oc : outcomes)
      if (!oc.clip_note.empty()) refused += (refused.empty() ? "" : "; ") + oc.clip_note;
    if (!refused.empty() && o.strict)
      throw Failure("refused under --strict, nothing recorded: " + refused);

    // Persist: the trial, then u_{k+1} in place, both under the lock.
    const long k = outcomes.front().record.report.iteration;
    std::vector<AxisRecord> records;
    records.reserve(axes);
    for (auto& oc : outcomes) {
      if (oc.record.report.iteration != k)
        throw Failure(o.store.string() +
                      ": the store is damaged: the axes are at different trials");
      records.push_back(std::move(oc.record));
    }
    // u_{k+1} is formatted, written and fsync'ed into its (unnamed) temporary file on a
    // thread of its own while the store writes and commits the trial; it replaces the output
    // only after the commit, so the crash guarantee's order (store, then output) stays.
    ColumnRefs outputs;
    for (const auto& r : records) outputs.push_back(&r.output);
    PreparedOutput prepared(in.out, names, outputs, time_step(job));
    store.record(k, in.hash, o.force, records);
    timer("store writes");
    ILC_FAULT_POINT("before-commit");
    store.commit();
    ILC_FAULT_POINT("after-commit");
    timer("commit");
    prepared.commit();
    if (timer.on())
      err << "ilc: timing:   output thread: formatted, written and fsync'ed "
          << prepared.prepared_after() << " s after its start; the commit waited "
          << prepared.waited() << " s for it\n";
    timer("output written (beside the store) and in place");
    for (std::size_t a = 0; a < axes; ++a) outcomes[a].record = std::move(records[a]);

    print_update(o, job, outcomes, k, o.force && last && last->measured_hash == in.hash, out, err);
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
      auto num = [](const std::optional<double>& v) {
        return v ? json_number(*v) : std::string("null");
      };
      out << "  {\"iteration\": " << h.trial.iteration << ", \"axis\": " << json_string(h.axis_name)
          << ", \"kappa\": " << num(h.kappa) << ", \"p\": " << num(h.p)
          << ", \"r_delta\": " << num(h.r_delta) << ", \"norm_inf\": " << json_number(h.norm_inf)
          << ", \"norm_2\": " << json_number(h.norm_2)
          << ", \"clipped\": " << (h.clipped ? "true" : "false")
          << ", \"diverging\": " << (h.diverging ? "true" : "false");
      // Model-free and constrained axes only (the rows of the other axes are as before).
      if (h.kind != TrialKind::ordinary) out << ", \"kind\": \"" << kind_name(h.kind) << "\"";
      if (h.solver_iterations)
        out << ", \"solver_iterations\": " << *h.solver_iterations
            << ", \"kkt_residual\": " << num(h.solver_residual)
            << ", \"active_constraints\": " << h.active_constraints.value_or(0);
      out << "}";
    }
    out << (first ? "]\n" : "\n]\n");
    return exit_ok;
  }
  // A table with columns as wide as their widest value. The kind of trial and the QP solver's
  // report are columns only when an axis has them (model_free; constraints).
  const bool kinds = std::any_of(rows.begin(), rows.end(),
                                 [](const HistoryRow& h) { return h.kind != TrialKind::ordinary; });
  const bool solver = std::any_of(rows.begin(), rows.end(), [](const HistoryRow& h) {
    return h.solver_iterations.has_value();
  });
  std::vector<std::vector<std::string>> table = {
      {"iteration", "axis", "kappa", "p", "r_delta", "norm_inf", "norm_2"}};
  if (kinds) table.front().push_back("kind");
  if (solver)
    for (const char* c : {"qp_iterations", "kkt_residual", "active_bounds"})
      table.front().push_back(c);
  table.front().push_back("status");
  for (const auto& h : rows) {
    std::string status;
    auto add = [&](const char* s) {
      if (!status.empty()) status += ',';
      status += s;
    };
    if (h.trial.abandoned) add("abandoned");
    if (h.trial.pruned) add("pruned");
    if (h.diverging) add("diverging");
    if (h.clipped) add("clipped");
    if (h.trial.forced) add("forced");
    std::vector<std::string> row = {std::to_string(h.trial.iteration),
                                    h.axis_name,
                                    opt(h.kappa),
                                    opt(h.p),
                                    opt(h.r_delta),
                                    format_number(h.norm_inf),
                                    format_number(h.norm_2)};
    if (kinds) row.emplace_back(h.kind == TrialKind::ordinary ? "-" : kind_name(h.kind));
    if (solver) {
      auto count = [](const std::optional<long>& v) {
        return v ? std::to_string(*v) : std::string("-");
      };
      row.push_back(count(h.solver_iterations));
      row.push_back(opt(h.solver_residual));
      row.push_back(count(h.active_constraints));
    }
    row.push_back(status.empty() ? "ok" : status);
    table.push_back(std::move(row));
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

namespace {

/// `ilc export` of a model_free job (every axis is then model_free): both trials of iteration
/// k. measured.csv and applied.csv are the nominal trial's, adjoint_input.csv the adjoint input
/// written after it; when the adjoint trial is recorded, adjoint_measured.csv,
/// adjoint_applied.csv and u_next.csv (u_{k+1}) too.
int export_model_free(const ExportOptions& o, Store& store, const Job& job, const TrialInfo& trial,
                      std::vector<AxisRecord> records, const std::string& ext, std::ostream& out) {
  const int axes = static_cast<int>(job.axes.size());
  std::vector<AxisRecord> nominal;
  std::vector<AxisRecord> adjoint;
  if (records.front().report.adjoint_trial) {
    adjoint = std::move(records);
    std::optional<TrialInfo> pair;
    for (const auto& t : store.trials())
      if (t.trial < trial.trial && t.iteration == trial.iteration && t.abandoned == trial.abandoned)
        pair = t;
    if (!pair)
      throw Failure(store.path() + ": the store is damaged: the adjoint trial of trial " +
                    std::to_string(trial.iteration) + " (record " + std::to_string(trial.trial) +
                    ") has no nominal trial");
    nominal = store.load(pair->trial, axes, true);
  } else {
    nominal = std::move(records);
  }
  std::error_code ec;
  std::filesystem::create_directories(o.dir, ec);
  if (ec) throw Failure(o.dir.string() + ": cannot create the directory (" + ec.message() + ")");
  const auto names = job.axis_names();
  const auto ts = time_step(job);
  std::string files;
  auto write = [&](const char* stem, std::vector<AxisRecord>& from, VectorXd AxisRecord::*member) {
    std::vector<VectorXd> cols;
    for (auto& r : from) cols.push_back(std::move(r.*member));
    const std::string file = stem + ext;
    write_signals(o.dir / file, names, cols, ts);
    if (!files.empty()) files += ", ";
    files += file;
  };
  // The adjoint input as written: the nominal record's output.
  write("measured", nominal, &AxisRecord::measured);
  write("applied", nominal, &AxisRecord::applied);
  write("adjoint_input", nominal, &AxisRecord::output);
  if (!adjoint.empty()) {
    write("adjoint_measured", adjoint, &AxisRecord::measured);
    write("adjoint_applied", adjoint, &AxisRecord::applied);
    write("u_next", adjoint, &AxisRecord::output);
  }
  out << "exported trial " << o.iteration << (trial.abandoned ? " (abandoned)" : "")
      << (adjoint.empty() ? " (nominal; its adjoint trial is not recorded yet)"
                          : " and its adjoint trial")
      << " to " << o.dir.string() << ": " << files << "\n";
  return exit_ok;
}

}  // namespace

int run_export(const ExportOptions& o, std::ostream& out, std::ostream& err) {
  PhaseTimer timer(err);
  // The format: --format, else the one DIR's name ends in, else CSV; the two must agree.
  const std::optional<SignalFormat> named = named_signal_format(o.dir);
  const SignalFormat format =
      o.format ? parse_signal_format(*o.format).value() : named.value_or(SignalFormat::csv);
  if (o.format && named && *named != format)
    throw InputError("--format " + *o.format + ": contradicts --out " +
                     escape_for_message(o.dir.string()) + ", whose name ends in ." +
                     to_string(*named) + "; expected the same format, or a directory name " +
                     "without .csv, .npy or .mat");
  Store store(o.store, Store::Access::read_only);
  const OpenedJob opened = open_job(store);
  const Job& job = opened.job;
  const auto trial = store.trial_at(o.iteration);
  if (!trial) {
    const auto last = store.last_active_trial();
    throw InputError(o.store.string() + ": --iteration " + std::to_string(o.iteration) +
                     ": no such trial, expected " +
                     (last ? "0.." + std::to_string(last->iteration)
                           : std::string("a recorded trial (none yet)")));
  }
  timer("open store and job");
  auto records = store.load(trial->trial, static_cast<int>(job.axes.size()), true);
  timer("load the trial's signals");
  const std::string ext = std::string(".") + to_string(format);
  if (job.axes.front().algorithm == AlgorithmKind::model_free)
    return export_model_free(o, store, job, *trial, std::move(records), ext, out);
  std::error_code ec;
  std::filesystem::create_directories(o.dir, ec);
  if (ec) throw Failure(o.dir.string() + ": cannot create the directory (" + ec.message() + ")");
  const auto names = job.axis_names();
  // The files are prepared at once, each on a thread of its own (formatted, written and
  // fsync'ed beside its name), so that one file's fsync overlaps the others' formatting; then
  // each is put in place. The signals are used where the records hold them, never copied.
  bool any_z = false;
  for (const auto& r : records) any_z = any_z || r.next.z_hat.size() > 0;
  // The z_hat of an axis that has none: zeros, allocated only when some axis has one.
  const VectorXd zeros = any_z ? VectorXd::Zero(job.samples) : VectorXd();
  const std::vector<std::pair<std::string, std::function<const VectorXd*(const AxisRecord&)>>>
      signals = {
          {"measured", [](const AxisRecord& r) { return &r.measured; }},
          {"applied", [](const AxisRecord& r) { return &r.applied; }},
          {"u_next", [](const AxisRecord& r) { return &r.output; }},
          {"z_hat_next",
           [&](const AxisRecord& r) { return r.next.z_hat.size() ? &r.next.z_hat : &zeros; }},
      };
  const auto ts = time_step(job);
  std::vector<std::unique_ptr<PreparedOutput>> prepared;
  std::string files;
  for (const auto& [stem, get] : signals) {
    if (stem == "z_hat_next" && !any_z) continue;
    ColumnRefs cols;
    for (const auto& r : records) cols.push_back(get(r));
    prepared.push_back(
        std::make_unique<PreparedOutput>(o.dir / (stem + ext), format, names, cols, ts));
    files += (files.empty() ? "" : ", ") + stem + ext;
  }
  for (auto& p : prepared) p->commit();
  timer("write the signal files");
  out << "exported trial " << o.iteration << (trial->abandoned ? " (abandoned)" : "") << " to "
      << o.dir.string() << ": " << files << "\n";
  return exit_ok;
}

int run_rollback(const RollbackOptions& o, std::ostream& out, std::ostream& err) {
  std::optional<StoreLock> lock;
  lock_if_it_exists(lock, o.store, err);
  Store store = open_for_writing(o.store);
  if (!lock) lock.emplace(o.store, err);
  const OpenedJob opened = open_job(store);
  const Job& job = opened.job;
  std::optional<OutputFile> output;
  if (o.out) {
    std::vector<ProtectedFile> protect = store_files(store.path(), *lock);
    for (auto& r : job_references(job, job.source)) protect.push_back(std::move(r));
    output = check_output(*o.out, "--out", protect);
  }
  if (o.to < -1)
    throw InputError("--to " + std::to_string(o.to) +
                     ": out of range, expected -1 (back to u0) or a recorded trial");
  store.begin();
  try {
    const auto last = store.last_active_trial();
    std::vector<VectorXd> outputs(job.axes.size());
    // A model_free trial whose adjoint trial is not recorded: the state after it waits for that
    // adjoint trial (rollback --to names iterations; a pair is rolled back whole).
    bool waits = false;
    if (o.to >= 0) {
      const auto t = store.trial_at(o.to);
      if (!t || t->abandoned)
        throw InputError(o.store.string() + ": --to " + std::to_string(o.to) +
                         ": no such active trial, expected -1.." +
                         (last ? std::to_string(last->iteration) : std::string("-1")));
      if (t->pruned)
        throw InputError(o.store.string() + ": --to " + std::to_string(o.to) +
                         ": the signals of that trial were pruned ('ilc prune'), expected -1 or " +
                         reachable_text(store));
      auto recs = store.load(t->trial, static_cast<int>(job.axes.size()), false);
      waits = recs.front().next.nominal_u.size() > 0;
      for (std::size_t a = 0; a < recs.size(); ++a) outputs[a] = recs[a].output;
    } else if (o.out) {
      outputs = initial_inputs(job);
    }
    const int abandoned = store.abandon_after(o.to);
    store.add_event("rollback", "to " + std::to_string(o.to) + ", abandoned " +
                                    std::to_string(abandoned) + " trials");
    store.commit();
    if (output) write_signals(*output, job.axis_names(), outputs, time_step(job));
    if (waits) {
      out << "rolled back to the state after trial " << o.to << " (nominal): " << abandoned
          << " later trials marked abandoned; the next update takes the adjoint trial of trial "
          << o.to;
      if (o.out) out << "; wrote its adjoint input to " << o.out->string();
    } else {
      out << "rolled back to the state after trial " << o.to << ": " << abandoned
          << " later trials marked abandoned; the next update records trial " << o.to + 1;
      if (o.out) out << "; wrote u_" << o.to + 1 << " to " << o.out->string();
    }
    out << "\n";
    if (abandoned == 0)
      err << "ilc: note: nothing to abandon, trial " << o.to << " is the last one\n";
    return exit_ok;
  } catch (...) {
    store.rollback_transaction();
    throw;
  }
}

int run_prune(const PruneOptions& o, std::ostream& out, std::ostream& err) {
  std::optional<StoreLock> lock;
  lock_if_it_exists(lock, o.store, err);
  Store store = open_for_writing(o.store);
  if (!lock) lock.emplace(o.store, err);
  std::error_code ec;
  const auto before = fs::file_size(o.store, ec);
  store.begin();
  Store::PruneResult result;
  try {
    result = store.prune(o.keep);
    ILC_FAULT_POINT("before-commit");
    store.commit();
  } catch (...) {
    store.rollback_transaction();
    throw;
  }
  ILC_FAULT_POINT("after-commit");
  // The freed pages go back to the file system; VACUUM is atomic (SQLite's journal), and a
  // crash during it leaves the pruned store of the commit above.
  if (!result.pruned.empty()) store.vacuum();
  const auto after = fs::file_size(o.store, ec);
  out << "pruned the signals of " << result.pruned.size() << " trials";
  if (result.materialised)
    out << " (" << result.materialised << " applied inputs copied into kept trials)";
  out << "; " << o.store.string() << " " << format_megabytes(before) << " -> "
      << format_megabytes(after) << "\n";
  out << "rollback --to and export reach " << reachable_text(store)
      << "; rollback --to -1 starts again from u0\n";
  return exit_ok;
}

int run_design(const DesignOptions& o, std::ostream& out, std::ostream&) {
  // The library validates the variances and the gain (one source of truth); a result that
  // overflows is refused here rather than printed as inf or nan.
  std::string given = "--r-n " + format_number(o.r_n);
  if (o.r_delta_d) given += " --r-delta-d " + format_number(*o.r_delta_d);
  if (o.kappa_inf) given += " --kappa-inf " + format_number(*o.kappa_inf);
  const std::string context = "design (" + given + ")";
  auto require_finite = [&](double v, const char* what) {
    if (!std::isfinite(v))
      throw InputError(context + ": " + what + " is " + format_number(v) +
                       ", expected inputs whose result is a finite number");
  };
  if (o.r_delta_d) {
    const double p = library_call(context, [&] { return ilc::p_infinity(o.r_n, *o.r_delta_d); });
    const double kappa =
        library_call(context, [&] { return ilc::kappa_infinity(o.r_n, *o.r_delta_d); });
    require_finite(p, "p_inf");
    require_finite(kappa, "kappa_inf");
    if (o.json)
      out << "{\"r_n\": " << json_number(o.r_n) << ", \"r_delta_d\": " << json_number(*o.r_delta_d)
          << ", \"p_inf\": " << json_number(p) << ", \"kappa_inf\": " << json_number(kappa)
          << "}\n";
    else
      out << "p_inf = " << format_number(p) << "\nkappa_inf = " << format_number(kappa) << "\n";
    return exit_ok;
  }
  if (!o.kappa_inf)
    throw InputError(
        "design: expected --r-delta-d Y (prints p_inf, kappa_inf) or --kappa-inf K (prints "
        "r_delta_d)");
  const double k = *o.kappa_inf;
  const double r = library_call(context, [&] { return ilc::r_delta_d_for_kappa(o.r_n, k); });
  require_finite(r, "r_delta_d");
  if (o.json)
    out << "{\"r_n\": " << json_number(o.r_n) << ", \"kappa_inf\": " << json_number(k)
        << ", \"r_delta_d\": " << json_number(r) << "}\n";
  else
    out << "r_delta_d = " << format_number(r) << "\n";
  return exit_ok;
}

namespace {

bool is_executable_file(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
}

}  // namespace

std::optional<fs::path> find_experiment() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  std::vector<fs::path> candidates;
  if (!ec) {
    candidates.push_back(self.parent_path() / experiment_executable);
#if defined(ILC_TOOL_BUILD_DIR) && defined(ILC_EXPERIMENT_BUILD_DIR)
    // The ilc of a build tree finds the experiment of the same build tree.
    std::error_code ec2;
    if (fs::equivalent(self.parent_path(), ILC_TOOL_BUILD_DIR, ec2) && !ec2)
      candidates.push_back(fs::path(ILC_EXPERIMENT_BUILD_DIR) / experiment_executable);
#endif
  }
  if (const char* path = std::getenv("PATH")) {
    std::string_view rest(path);
    while (true) {
      const auto colon = rest.find(':');
      const std::string_view dir = rest.substr(0, colon);
      candidates.push_back((dir.empty() ? fs::path(".") : fs::path(dir)) / experiment_executable);
      if (colon == std::string_view::npos) break;
      rest.remove_prefix(colon + 1);
    }
  }
  for (const auto& c : candidates)
    if (is_executable_file(c)) return c;
  return std::nullopt;
}

int run_experiment(const std::vector<std::string>& args, std::ostream& err) {
  const auto exe = find_experiment();
  if (!exe)
    throw Failure(
        std::string("experiment: ") + experiment_executable +
        " not found next to this ilc or on PATH; it is built with the robot experiment "
        "(MuJoCo): configure with -DILC_BUILD_ROBOT=ON, build the target ilc_experiment and "
        "install it (cmake --install) or put its directory on PATH");
  std::vector<std::string> full = {exe->string()};
  full.insert(full.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : full) argv.push_back(a.data());
  argv.push_back(nullptr);
  err.flush();
  ::execv(exe->c_str(), argv.data());
  throw Failure("experiment: cannot run " + exe->string() + " (" + std::strerror(errno) + ")");
}

}  // namespace ilc::app
