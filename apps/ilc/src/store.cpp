#include "store.hpp"

#include "errors.hpp"
#include "files.hpp"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <unistd.h>

namespace ilc::app {
namespace {

static_assert(std::endian::native == std::endian::little || std::endian::native == std::endian::big);

// Signals are stored as little-endian IEEE doubles whatever the host.
std::vector<unsigned char> to_little_endian(const double* data, std::size_t count) {
  std::vector<unsigned char> out(count * 8);
  std::memcpy(out.data(), data, out.size());
  if constexpr (std::endian::native == std::endian::big)
    for (std::size_t i = 0; i < count; ++i) std::reverse(out.begin() + 8 * i, out.begin() + 8 * i + 8);
  return out;
}

void from_little_endian(const void* blob, std::size_t bytes, double* out) {
  std::memmove(out, blob, bytes);
  if constexpr (std::endian::native == std::endian::big) {
    auto* p = reinterpret_cast<unsigned char*>(out);
    for (std::size_t i = 0; i < bytes / 8; ++i) std::reverse(p + 8 * i, p + 8 * i + 8);
  }
}

std::string now_utc() {
  auto t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

const char* schema_sql = R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE job(id INTEGER PRIMARY KEY CHECK (id = 1), source TEXT NOT NULL, yaml TEXT NOT NULL);
CREATE TABLE axes(axis INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE, algorithm TEXT NOT NULL,
                  reference BLOB);
CREATE TABLE trials(trial INTEGER PRIMARY KEY, iteration INTEGER NOT NULL,
                    abandoned INTEGER NOT NULL DEFAULT 0, forced INTEGER NOT NULL DEFAULT 0,
                    measured_hash INTEGER NOT NULL, recorded_at TEXT NOT NULL);
CREATE TABLE trial_axes(trial INTEGER NOT NULL REFERENCES trials(trial),
                        axis INTEGER NOT NULL REFERENCES axes(axis),
                        kappa REAL, p REAL, r_delta REAL, norm_inf REAL NOT NULL, norm_2 REAL NOT NULL,
                        clipped INTEGER NOT NULL, diverging INTEGER NOT NULL, growth INTEGER NOT NULL,
                        next_iteration INTEGER NOT NULL, next_p REAL NOT NULL,
                        next_P_rows INTEGER NOT NULL,
                        PRIMARY KEY (trial, axis));
CREATE TABLE signals(trial INTEGER NOT NULL, axis INTEGER NOT NULL, kind TEXT NOT NULL,
                     data BLOB NOT NULL, PRIMARY KEY (trial, axis, kind));
CREATE TABLE events(id INTEGER PRIMARY KEY, at TEXT NOT NULL, kind TEXT NOT NULL, detail TEXT NOT NULL);
)sql";

void configure(Database& db) {
  db.exec("PRAGMA journal_mode=DELETE");
  db.exec("PRAGMA synchronous=FULL");
  db.exec("PRAGMA foreign_keys=ON");
  db.exec("PRAGMA cache_size=-65536");
  // Large signals are read straight from the mapped file instead of page by page.
  db.exec("PRAGMA mmap_size=4294967296");
}

std::filesystem::path checked_existing(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw InputError(path.string() + ": no such store, expected a store created by 'ilc init'");
  if (std::filesystem::is_directory(path, ec))
    throw InputError(path.string() + ": is a directory, expected a store file created by 'ilc init'");
  if (::access(path.c_str(), R_OK | W_OK) != 0)
    throw InputError(path.string() + ": cannot open the store for reading and writing (" + std::strerror(errno) + ")");
  return path;
}

}  // namespace

std::uint64_t hash_signals(const std::vector<Eigen::VectorXd>& signals) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const auto& s : signals) {
    h = (h ^ static_cast<std::uint64_t>(s.size())) * 0x100000001b3ULL;
    for (Eigen::Index i = 0; i < s.size(); ++i) {
      std::uint64_t w;
      std::memcpy(&w, s.data() + i, 8);
      h = (h ^ w) * 0x100000001b3ULL;
      h ^= h >> 29;
    }
  }
  return h;
}

void Store::create(const std::filesystem::path& path, const std::string& job_yaml,
                   const std::string& job_source, const std::vector<std::string>& axis_names,
                   const std::vector<std::string>& algorithms,
                   const std::vector<Eigen::VectorXd>& references) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec))
    throw InputError(path.string() + ": the store exists already, expected a new file name (or remove it)");
  auto dir = path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
  std::string name = path.filename().string();
  name.insert(0, 1, '.');
  name += ".init-" + std::to_string(::getpid());
  std::string tmp = (dir / name).string();
  ::unlink(tmp.c_str());
  try {
    {
      Database db(tmp, true);
      db.exec("PRAGMA page_size=16384");
      configure(db);
      db.exec("BEGIN IMMEDIATE");
      db.exec(schema_sql);
      db.exec("PRAGMA application_id=" + std::to_string(application_id));
      db.exec("PRAGMA user_version=" + std::to_string(schema_version));
      auto meta = db.prepare("INSERT INTO meta(key, value) VALUES (?, ?)");
      meta.bind(1, std::string_view("schema_version")).bind(2, std::to_string(schema_version)).run();
      meta.bind(1, std::string_view("created_by")).bind(2, std::string_view("ilc " ILC_APP_VERSION)).run();
      meta.bind(1, std::string_view("created_at")).bind(2, now_utc()).run();
      db.prepare("INSERT INTO job(id, source, yaml) VALUES (1, ?, ?)").bind(1, job_source).bind(2, job_yaml).run();
      auto ax = db.prepare("INSERT INTO axes(axis, name, algorithm, reference) VALUES (?, ?, ?, ?)");
      for (std::size_t a = 0; a < axis_names.size(); ++a) {
        ax.bind(1, static_cast<std::int64_t>(a)).bind(2, axis_names[a]).bind(3, algorithms[a]);
        std::vector<unsigned char> bytes;
        if (a < references.size() && references[a].size() > 0) {
          bytes = to_little_endian(references[a].data(), static_cast<std::size_t>(references[a].size()));
          ax.bind_blob(4, bytes.data(), bytes.size());
        } else {
          ax.bind_null(4);
        }
        ax.run();
      }
      db.exec("INSERT INTO events(at, kind, detail) VALUES ('" + now_utc() + "', 'init', 'store created')");
      db.exec("COMMIT");
    }
    // Move into place without replacing a file that appeared meanwhile.
    if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, path.c_str(), RENAME_NOREPLACE) != 0) {
      int err = errno;
      if (err == EEXIST)
        throw InputError(path.string() + ": the store exists already, expected a new file name (or remove it)");
      throw Failure(path.string() + ": cannot move the new store into place (" + std::strerror(err) + ")");
    }
    sync_directory(dir);
  } catch (...) {
    ::unlink(tmp.c_str());
    ::unlink((tmp + "-journal").c_str());
    throw;
  }
}

Store::Store(const std::filesystem::path& path) : db_(checked_existing(path), false), path_(path.string()) {
  auto not_store = [&](const std::string& why) {
    throw InputError(path_ + ": not an ilc store (" + why + "), expected a store created by 'ilc init'");
  };
  int app = 0, version = 0;
  {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_.handle(), "PRAGMA application_id", -1, &st, nullptr) != SQLITE_OK) {
      std::string msg = sqlite3_errmsg(db_.handle());
      sqlite3_finalize(st);
      not_store(msg);
    }
    int rc = sqlite3_step(st);
    if (rc != SQLITE_ROW) {
      std::string msg = sqlite3_errmsg(db_.handle());
      sqlite3_finalize(st);
      not_store(msg);
    }
    app = sqlite3_column_int(st, 0);
    sqlite3_finalize(st);
  }
  if (app != application_id) not_store(app == 0 ? "an SQLite file without the ilc application id" : "an SQLite file of another application");
  {
    auto st = db_.prepare("PRAGMA user_version");
    st.step();
    version = static_cast<int>(st.integer(0));
  }
  if (version > schema_version)
    throw InputError(path_ + ": store schema version " + std::to_string(version) + " was written by a newer ilc, expected version " +
                     std::to_string(schema_version) + " or older (upgrade ilc)");
  if (version < 1) not_store("schema version " + std::to_string(version));
  configure(db_);
}

std::string Store::job_yaml() {
  auto st = db_.prepare("SELECT yaml FROM job WHERE id = 1");
  if (!st.step()) throw Failure(path_ + ": the store has no job");
  return st.text(0);
}

std::string Store::job_source() {
  auto st = db_.prepare("SELECT source FROM job WHERE id = 1");
  if (!st.step()) throw Failure(path_ + ": the store has no job");
  return st.text(0);
}

std::vector<Eigen::VectorXd> Store::references() {
  std::vector<Eigen::VectorXd> out;
  auto st = db_.prepare("SELECT reference FROM axes ORDER BY axis");
  while (st.step()) {
    Eigen::VectorXd v;
    if (!st.is_null(0)) {
      v.resize(static_cast<Eigen::Index>(st.blob_bytes(0) / 8));
      from_little_endian(st.blob(0), st.blob_bytes(0), v.data());
    }
    out.push_back(std::move(v));
  }
  return out;
}

void Store::begin() { db_.exec("BEGIN IMMEDIATE"); }
void Store::commit() { db_.exec("COMMIT"); }
void Store::rollback_transaction() {
  if (!sqlite3_get_autocommit(db_.handle())) sqlite3_exec(db_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
}

namespace {
TrialInfo read_trial(const Statement& st) {
  TrialInfo t;
  t.trial = st.integer(0);
  t.iteration = static_cast<long>(st.integer(1));
  t.abandoned = st.integer(2) != 0;
  t.forced = st.integer(3) != 0;
  t.measured_hash = static_cast<std::uint64_t>(st.integer(4));
  t.recorded_at = st.text(5);
  return t;
}
constexpr const char* trial_columns = "SELECT trial, iteration, abandoned, forced, measured_hash, recorded_at FROM trials ";
}  // namespace

std::optional<TrialInfo> Store::last_active_trial() {
  auto st = db_.prepare(std::string(trial_columns) + "WHERE abandoned = 0 ORDER BY trial DESC LIMIT 1");
  if (!st.step()) return std::nullopt;
  return read_trial(st);
}

std::vector<TrialInfo> Store::trials() {
  std::vector<TrialInfo> out;
  auto st = db_.prepare(std::string(trial_columns) + "ORDER BY trial");
  while (st.step()) out.push_back(read_trial(st));
  return out;
}

std::optional<TrialInfo> Store::trial_at(long iteration) {
  auto st = db_.prepare(std::string(trial_columns) + "WHERE iteration = ? ORDER BY abandoned ASC, trial DESC LIMIT 1");
  st.bind(1, static_cast<std::int64_t>(iteration));
  if (!st.step()) return std::nullopt;
  return read_trial(st);
}

Eigen::VectorXd Store::signal(std::int64_t trial, int axis, const char* kind, bool required) {
  auto st = db_.prepare("SELECT rowid, length(data) FROM signals WHERE trial = ? AND axis = ? AND kind = ?");
  st.bind(1, trial).bind(2, static_cast<std::int64_t>(axis)).bind(3, std::string_view(kind));
  Eigen::VectorXd v;
  if (!st.step()) {
    if (required)
      throw Failure(path_ + ": the store is damaged: signal '" + kind + "' of trial " + std::to_string(trial) + " axis " +
                    std::to_string(axis) + " is missing");
    return v;
  }
  const std::int64_t rowid = st.integer(0);
  const auto bytes = static_cast<std::size_t>(st.integer(1));
  if (bytes % 8 != 0) throw Failure(path_ + ": the store is damaged: signal '" + kind + "' has " + std::to_string(bytes) + " bytes");
  v.resize(static_cast<Eigen::Index>(bytes / 8));
  if (bytes == 0) return v;
  // Incremental blob I/O reads straight into the vector, without SQLite's own copy.
  sqlite3_blob* blob = nullptr;
  if (sqlite3_blob_open(db_.handle(), "main", "signals", "data", rowid, 0, &blob) != SQLITE_OK) {
    sqlite3_blob_close(blob);
    db_.fail("cannot open signal '" + std::string(kind) + "'");
  }
  const int rc = sqlite3_blob_read(blob, v.data(), static_cast<int>(bytes), 0);
  sqlite3_blob_close(blob);
  if (rc != SQLITE_OK) db_.fail("cannot read signal '" + std::string(kind) + "'");
  if constexpr (std::endian::native == std::endian::big) from_little_endian(v.data(), bytes, v.data());
  return v;
}

void Store::put_signal(std::int64_t trial, int axis, const char* kind, const Eigen::VectorXd& v) {
  auto st = db_.prepare("INSERT INTO signals(trial, axis, kind, data) VALUES (?, ?, ?, ?)");
  st.bind(1, trial).bind(2, static_cast<std::int64_t>(axis)).bind(3, std::string_view(kind));
  if constexpr (std::endian::native == std::endian::little) {
    st.bind_blob(4, v.data(), static_cast<std::size_t>(v.size()) * 8);
    st.run();
  } else {
    auto bytes = to_little_endian(v.data(), static_cast<std::size_t>(v.size()));
    st.bind_blob(4, bytes.data(), bytes.size());
    st.run();
  }
}

std::vector<AxisRecord> Store::load(std::int64_t trial, int axes, bool signals) {
  std::vector<AxisRecord> out(static_cast<std::size_t>(axes));
  auto st = db_.prepare(
      "SELECT t.iteration, a.axis, a.kappa, a.p, a.r_delta, a.norm_inf, a.norm_2, a.clipped, a.diverging, a.growth, "
      "a.next_iteration, a.next_p, a.next_P_rows FROM trial_axes a JOIN trials t ON t.trial = a.trial "
      "WHERE a.trial = ? ORDER BY a.axis");
  st.bind(1, trial);
  int found = 0;
  while (st.step()) {
    const int axis = static_cast<int>(st.integer(1));
    if (axis < 0 || axis >= axes) throw Failure(path_ + ": the store is damaged: axis " + std::to_string(axis) + " out of range");
    AxisRecord& r = out[static_cast<std::size_t>(axis)];
    r.report.iteration = static_cast<long>(st.integer(0));
    r.report.kappa = st.optional_real(2);
    r.report.p = st.optional_real(3);
    r.report.r_delta = st.optional_real(4);
    r.report.norm_inf = st.real(5);
    r.report.norm_2 = st.real(6);
    r.clipped = st.integer(7) != 0;
    r.diverging = st.integer(8) != 0;
    r.growth = static_cast<int>(st.integer(9));
    r.next.iteration = static_cast<long>(st.integer(10));
    r.next.p = st.real(11);
    const auto P_rows = static_cast<Eigen::Index>(st.integer(12));
    r.next.u = signal(trial, axis, "u", true);
    r.next.z_hat = signal(trial, axis, "z_hat", true);
    if (P_rows > 0) {
      Eigen::VectorXd flat = signal(trial, axis, "P", true);
      if (flat.size() != P_rows * P_rows) throw Failure(path_ + ": the store is damaged: P has the wrong size");
      r.next.P = Eigen::Map<Eigen::MatrixXd>(flat.data(), P_rows, P_rows);
    }
    r.output = r.clipped ? signal(trial, axis, "output", true) : r.next.u;
    if (signals) {
      r.measured = signal(trial, axis, "measured", true);
      r.applied = signal(trial, axis, "applied", true);
    }
    ++found;
  }
  if (found != axes)
    throw Failure(path_ + ": the store is damaged: trial " + std::to_string(trial) + " has " + std::to_string(found) +
                  " axes, expected " + std::to_string(axes));
  return out;
}

std::int64_t Store::record(long iteration, std::uint64_t measured_hash, bool forced,
                           const std::vector<AxisRecord>& axes) {
  db_.prepare("INSERT INTO trials(iteration, abandoned, forced, measured_hash, recorded_at) VALUES (?, 0, ?, ?, ?)")
      .bind(1, static_cast<std::int64_t>(iteration))
      .bind(2, static_cast<std::int64_t>(forced))
      .bind(3, static_cast<std::int64_t>(measured_hash))
      .bind(4, now_utc())
      .run();
  const std::int64_t trial = db_.last_insert_rowid();
  auto st = db_.prepare(
      "INSERT INTO trial_axes(trial, axis, kappa, p, r_delta, norm_inf, norm_2, clipped, diverging, growth, "
      "next_iteration, next_p, next_P_rows) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  for (std::size_t i = 0; i < axes.size(); ++i) {
    const AxisRecord& r = axes[i];
    const int axis = static_cast<int>(i);
    st.bind(1, trial).bind(2, static_cast<std::int64_t>(axis));
    st.bind(3, r.report.kappa).bind(4, r.report.p).bind(5, r.report.r_delta);
    st.bind(6, r.report.norm_inf).bind(7, r.report.norm_2);
    st.bind(8, static_cast<std::int64_t>(r.clipped)).bind(9, static_cast<std::int64_t>(r.diverging));
    st.bind(10, static_cast<std::int64_t>(r.growth));
    st.bind(11, static_cast<std::int64_t>(r.next.iteration)).bind(12, r.next.p);
    st.bind(13, static_cast<std::int64_t>(r.next.P.rows()));
    st.run();
    put_signal(trial, axis, "measured", r.measured);
    put_signal(trial, axis, "applied", r.applied);
    put_signal(trial, axis, "u", r.next.u);
    put_signal(trial, axis, "z_hat", r.next.z_hat);
    if (r.next.P.size() > 0) {
      Eigen::VectorXd flat = Eigen::Map<const Eigen::VectorXd>(r.next.P.data(), r.next.P.size());
      put_signal(trial, axis, "P", flat);
    }
    if (r.clipped) put_signal(trial, axis, "output", r.output);
  }
  return trial;
}

int Store::abandon_after(long iteration) {
  auto st = db_.prepare("UPDATE trials SET abandoned = 1 WHERE abandoned = 0 AND iteration > ?");
  st.bind(1, static_cast<std::int64_t>(iteration));
  st.run();
  return sqlite3_changes(db_.handle());
}

void Store::add_event(const std::string& kind, const std::string& detail) {
  db_.prepare("INSERT INTO events(at, kind, detail) VALUES (?, ?, ?)").bind(1, now_utc()).bind(2, kind).bind(3, detail).run();
}

std::vector<HistoryRow> Store::history() {
  std::vector<HistoryRow> out;
  auto st = db_.prepare(
      "SELECT t.trial, t.iteration, t.abandoned, t.forced, t.measured_hash, t.recorded_at, a.axis, x.name, a.kappa, a.p, "
      "a.r_delta, a.norm_inf, a.norm_2, a.clipped, a.diverging FROM trials t JOIN trial_axes a ON a.trial = t.trial "
      "JOIN axes x ON x.axis = a.axis ORDER BY t.trial, a.axis");
  while (st.step()) {
    HistoryRow h;
    h.trial = read_trial(st);
    h.axis = static_cast<int>(st.integer(6));
    h.axis_name = st.text(7);
    h.kappa = st.optional_real(8);
    h.p = st.optional_real(9);
    h.r_delta = st.optional_real(10);
    h.norm_inf = st.real(11);
    h.norm_2 = st.real(12);
    h.clipped = st.integer(13) != 0;
    h.diverging = st.integer(14) != 0;
    out.push_back(std::move(h));
  }
  return out;
}

}  // namespace ilc::app
