// The store: one SQLite file holding the job, each axis's learning state and the whole trial
// history. docs/cli.md describes the schema, the checksums and the crash-safety argument.
//
// Every row that a later command trusts carries an XXH3-64 checksum over its key and its values
// (signals: over the key and the bytes), verified whenever the row is read; a `head` row holds
// n, the number of axes and trials and a chained checksum of all trial rows, so that a lost or
// resurrected trial row is detected too. Any mismatch throws Failure "<store>: the store is
// damaged: ..." naming the trial and the axis.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <ilc/algorithms.hpp>
#include <optional>
#include <string>
#include <vector>

#include "sqlite.hpp"

namespace ilc::app {

/// One axis of one recorded trial k.
struct AxisRecord {
  /// kappa_k, p_k, r_Delta,k, norms of z_k, the QP solver's report (constrained axes) and
  /// whether it was a model-free adjoint trial: every field is stored.
  ilc::TrialReport report;
  /// The learning state after the trial (u_{k+1} as computed), every field: z_hat, p, P and a
  /// model-free axis's nominal_u, nominal_z while it waits for the adjoint trial.
  ilc::LearningState next;
  Eigen::VectorXd measured;  ///< y_k as read from the file
  Eigen::VectorXd applied;   ///< the input applied in trial k
  /// The record number of the trial whose output `applied` equals bit for bit (the usual case:
  /// the machine applied what ilc wrote last); record() then does not store it again, and
  /// load() reads it from that trial. 0: `applied` is stored itself.
  std::int64_t applied_from = 0;
  Eigen::VectorXd output;  ///< u_{k+1} as written (clipped); equals next.u when !clipped
  bool clipped = false;
  bool diverging = false;  ///< the watchdog fired on this trial
  /// Set by Store::load_rows(): the learning state's signals are not read yet; the stored
  /// state's P has this many rows and a waiting state's nominal signals exist (waits).
  bool state_pending = false;
  std::int64_t pending_P_rows = 0;
  bool pending_waits = false;
  int growth = 0;  ///< consecutive trials up to k in which |z|_2 grew
};

struct TrialInfo {
  std::int64_t trial = 0;  ///< sequence number of the update, 1, 2, ...
  long iteration = 0;      ///< k
  bool abandoned = false;
  bool forced = false;
  bool pruned = false;  ///< its signals were removed by `ilc prune` (its summary rows stay)
  std::uint64_t measured_hash = 0;
  std::string recorded_at;
};

/// What a recorded trial was for its axis.
enum class TrialKind {
  ordinary,  ///< every algorithm but model_free
  nominal,   ///< model_free: trial k with u_k; the state then waits for the adjoint trial
  adjoint,   ///< model_free: the adjoint trial of trial k (u_k + alpha rev(e_k))
};

struct HistoryRow {
  TrialInfo trial;
  int axis = 0;
  std::string axis_name;
  std::optional<double> kappa, p, r_delta;
  double norm_inf = 0.0, norm_2 = 0.0;
  bool clipped = false, diverging = false;
  TrialKind kind = TrialKind::ordinary;
  std::optional<long> solver_iterations;   ///< constrained axes: the QP solver's report
  std::optional<double> solver_residual;   ///< relative KKT residual reached
  std::optional<long> active_constraints;  ///< samples of u_{k+1} at a bound
};

/// A 64-bit hash of the measured signals of all axes (for duplicate detection).
std::uint64_t hash_signals(const std::vector<Eigen::VectorXd>& signals);

class Store {
 public:
  /// 4: model-free axes (trial_axes.adjoint, trial_axes.next_waits with the signals nominal_u
  /// and nominal_z of a waiting state) and the QP solver's report of constrained axes
  /// (solver_iterations, solver_residual, active_constraints). 3: an applied input equal to the
  /// previous trial's output is stored once (by reference, trial_axes.applied_from) and trials
  /// can be pruned (trials.pruned). 2: checksums and the head row. Versions 2 and 3 are read as
  /// they are and migrated in place by the first read-write open (one transaction, no row
  /// rewritten). Version 1 stores (no checksums) are refused.
  static constexpr int schema_version = 4;
  static constexpr int application_id = 0x494C4331;  // "ILC1"

  enum class Access {
    read_write,  ///< update, rollback, init
    read_only,   ///< history, export: SQLITE_OPEN_READONLY, works on a read-only file or filesystem
  };

  /// Creates the store at path from the job (its text, as given, is kept verbatim) with one
  /// row per axis and the references (each empty or of `samples` values). Built in a temporary
  /// file and moved into place, so a crash never leaves a half-made store. Throws InputError
  /// when path exists.
  static void create(const std::filesystem::path& path, const std::string& job_yaml,
                     const std::string& job_source, const std::vector<std::string>& axis_names,
                     const std::vector<std::string>& algorithms,
                     const std::vector<Eigen::VectorXd>& references, Eigen::Index samples);

  /// Opens an existing store. Throws InputError (exit 2) when the file is missing, is not an
  /// ilc store or was written by another schema version; Failure (exit 1) when it is an ilc
  /// store that is damaged.
  /// A read-write open of a schema-2 or -3 store migrates it to schema 4 in one transaction;
  /// before_migration_commit runs just before that commit (the crash tests' fault point).
  explicit Store(const std::filesystem::path& path, Access access = Access::read_write,
                 const std::function<void()>& before_migration_commit = {});
  /// The schema version of the file as opened (2 or 3 only for a read-only open of such a store).
  int version() const { return version_; }

  const std::string& path() const { return path_; }
  /// n, the samples per signal (from the checksummed head row).
  Eigen::Index samples() const { return samples_; }
  /// The number of axes (from the checksummed head row).
  int axes() const { return axes_; }
  std::string job_yaml();
  std::string job_source();
  /// Per axis in job order; empty vectors for axes without a reference.
  std::vector<Eigen::VectorXd> references();

  /// BEGIN IMMEDIATE: takes the write lock before anything is read for the update.
  void begin();
  void commit();
  void rollback_transaction();

  std::optional<TrialInfo> last_active_trial();
  std::vector<TrialInfo> trials();
  /// The trial with this iteration that is active, else the last abandoned one.
  std::optional<TrialInfo> trial_at(long iteration);
  /// The latest active trial whose measured signals equal `measured` bit for bit (any trial,
  /// not only the last); `hash` is hash_signals(measured), compared first.
  std::optional<TrialInfo> find_measured(std::uint64_t hash,
                                         const std::vector<Eigen::VectorXd>& measured);
  /// All axes of a recorded trial. With signals = false the vectors in each record stay empty
  /// except next.u, next.z_hat, next.P and output (what the next update needs). An applied
  /// input stored by reference is read from the trial it refers to. Throws InputError for a
  /// pruned trial.
  std::vector<AxisRecord> load(std::int64_t trial, int axes, bool signals);
  /// As load(trial, axes, false), but without the learning state's signals either: each
  /// record holds its scalars (and state_pending), and load_state() reads the signals of one
  /// axis when it is needed. An update reads an axis's 24 MB (at n = 10^6) just before it
  /// learns it, into the memory the axis before it gave back, instead of 24 MB per axis up
  /// front.
  std::vector<AxisRecord> load_rows(std::int64_t trial, int axes);
  /// Reads next.u, next.z_hat, next.P, a waiting state's nominal_u and nominal_z and the
  /// output of axis `axis` of record `r` of trial `t`, given by load_rows(); clears
  /// state_pending. Throws as load() does for a damaged signal.
  void load_state(const TrialInfo& t, int axis, AxisRecord& r);
  /// Writes the measured signals y_k (one per axis, in job order) of the trial that the next
  /// record() of this transaction appends, inside begin() / commit(). Called before the
  /// learning step, their bytes go to the disk while it runs, so that the commit's fsync has
  /// less to wait for. record() then writes every other row and signal of the trial but not
  /// these again: the `measured` of its records must be these signals (checked in debug
  /// builds). Throws Failure (nothing written) for a signal that is not of n samples.
  void record_measured(const std::vector<Eigen::VectorXd>& measured);
  /// Writes the signals of one axis (all but the measured one: the applied input unless it is
  /// kept by reference, u, z_hat, P, the clipped output, a waiting state's nominal_u and
  /// nominal_z) of the trial that the next record() appends, after record_measured() and as
  /// soon as that axis is learned: their bytes go to the disk while the next axes learn.
  /// record() then writes the axis's row but not these signals again; its record must hold the
  /// same applied_from (checked), and its measured, applied, next.u and next.z_hat may be
  /// given back (empty) once they are written: the next axes reuse their memory. Throws
  /// Failure (nothing written) as record() does for a value that cannot be stored.
  void record_signals(std::size_t axis, const AxisRecord& r);
  /// Appends trial `iteration` with one record per axis; returns its sequence number. Throws
  /// Failure (nothing recorded) when a value cannot be stored exactly (NaN, a signal of the
  /// wrong length).
  std::int64_t record(long iteration, std::uint64_t measured_hash, bool forced,
                      const std::vector<AxisRecord>& axes);
  /// What prune() did.
  struct PruneResult {
    std::vector<TrialInfo> pruned;     ///< trials whose signals were removed now
    std::vector<TrialInfo> reachable;  ///< active trials with signals: rollback --to reaches them
    int materialised = 0;  ///< applied inputs copied from a pruned trial into a kept one
  };
  /// Removes the signals of every trial except the last `keep` active ones (keep >= 1: the last
  /// trial's state is what the next update learns from); every trial's summary rows stay. A
  /// kept trial whose applied input refers to a pruned trial gets its own copy first. Call
  /// inside begin() / commit().
  PruneResult prune(int keep);
  /// VACUUM: gives the pages freed by prune() back to the file system (outside a transaction).
  void vacuum();
  /// Marks the active trials after iteration as abandoned; returns how many.
  int abandon_after(long iteration);
  void add_event(const std::string& kind, const std::string& detail);
  std::vector<HistoryRow> history();

 private:
  struct Head {
    std::int64_t samples = 0, axes = 0, trials = 0;
    std::uint64_t digest = 0;
  };
  struct AxisRow;

  std::string path_;
  Database db_;
  Eigen::Index samples_ = 0;
  int axes_ = 0;
  int version_ = schema_version;
  std::vector<std::string> axis_names_;
  std::vector<Eigen::VectorXd> references_;
  /// The trial record whose measured signals record_measured() wrote in the open transaction
  /// (0: none), and their checksums (for record()'s debug check).
  std::int64_t measured_trial_ = 0;
  std::vector<std::uint64_t> measured_sums_;
  /// Per axis: its signals were written by record_signals(), with this applied_from.
  std::vector<bool> signals_written_;
  std::vector<std::int64_t> applied_written_;
  /// Device and inode of the store file, to find SQLite's descriptor of it (start_writeback).
  std::uint64_t device_ = 0, inode_ = 0;

  [[noreturn]] void damaged(const std::string& what) const;
  void check_identity();
  Head read_head();
  void write_head(const Head& head);
  void load_axes();
  void migrate(const std::function<void()>& before_commit);
  /// The output sent after trial record `trial` (u_{k+1}, or the clipped output), for the
  /// applied input of record `by` that refers to it.
  Eigen::VectorXd output_of(std::int64_t trial, int axis, const TrialInfo& by);
  /// All trial rows in order, each checksum verified and the whole list checked against the head.
  std::vector<TrialInfo> verified_trials();
  TrialInfo verified_trial(std::int64_t trial);
  std::string where(const TrialInfo& t, int axis) const;
  Eigen::VectorXd signal(const TrialInfo& t, int axis, const char* kind, std::size_t expected_bytes,
                         bool zero_allowed);
  /// Writes one signal row; returns its checksum.
  std::uint64_t put_signal(std::int64_t trial, int axis, const char* kind,
                           const Eigen::VectorXd& v);
  void forget_written();
  bool written_ahead(std::size_t axis) const {
    return axis < signals_written_.size() && signals_written_[axis];
  }
  /// load_rows() of a verified trial.
  std::vector<AxisRecord> rows_of(const TrialInfo& info, int axes);
  /// Throws Failure "...; nothing recorded" when record `r` of axis i cannot be stored exactly:
  /// its scalars, and with `signals` the lengths of its signals.
  void check_record(std::size_t i, const AxisRecord& r, bool signals) const;
  /// Every signal of an axis's record but the measured one.
  void put_axis_signals(std::int64_t trial, int axis, const AxisRecord& r);
  /// The record number the next record() appends (max + 1, under the transaction's lock).
  std::int64_t next_trial();
  /// Starts the writeback of the store file's dirty pages (sync_file_range, a hint): the pages
  /// that SQLite spilled during the transaction go to the disk while the update goes on, and
  /// the commit's fsync finds less to write. Errors surface in that fsync.
  void start_writeback() const;
};

}  // namespace ilc::app
