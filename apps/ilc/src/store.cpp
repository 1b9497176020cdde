#include "store.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>

#include <algorithm>
#include <bit>
#include <cassert>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <map>

#include "errors.hpp"
#include "files.hpp"
#include "numbers.hpp"

namespace ilc::app {
namespace {

static_assert(std::endian::native == std::endian::little ||
              std::endian::native == std::endian::big);

// Signals are stored as little-endian IEEE doubles whatever the host.
std::vector<unsigned char> to_little_endian(const double* data, std::size_t count) {
  std::vector<unsigned char> out(count * 8);
  std::memcpy(out.data(), data, out.size());
  if constexpr (std::endian::native == std::endian::big)
    for (std::size_t i = 0; i < count; ++i)
      std::reverse(out.begin() + 8 * i, out.begin() + 8 * i + 8);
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
CREATE TABLE head(id INTEGER PRIMARY KEY CHECK (id = 1), samples INTEGER NOT NULL,
                  axes INTEGER NOT NULL, trials INTEGER NOT NULL, digest INTEGER NOT NULL,
                  checksum INTEGER NOT NULL);
CREATE TABLE job(id INTEGER PRIMARY KEY CHECK (id = 1), source TEXT NOT NULL, yaml TEXT NOT NULL,
                 checksum INTEGER NOT NULL);
CREATE TABLE axes(axis INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE, algorithm TEXT NOT NULL,
                  reference BLOB, checksum INTEGER NOT NULL);
CREATE TABLE trials(trial INTEGER PRIMARY KEY, iteration INTEGER NOT NULL,
                    abandoned INTEGER NOT NULL DEFAULT 0, forced INTEGER NOT NULL DEFAULT 0,
                    measured_hash INTEGER NOT NULL, recorded_at TEXT NOT NULL,
                    checksum INTEGER NOT NULL, pruned INTEGER NOT NULL DEFAULT 0);
CREATE TABLE trial_axes(trial INTEGER NOT NULL REFERENCES trials(trial),
                        axis INTEGER NOT NULL REFERENCES axes(axis),
                        kappa REAL, p REAL, r_delta REAL, norm_inf REAL NOT NULL, norm_2 REAL NOT NULL,
                        clipped INTEGER NOT NULL, diverging INTEGER NOT NULL, growth INTEGER NOT NULL,
                        next_iteration INTEGER NOT NULL, next_p REAL NOT NULL,
                        next_P_rows INTEGER NOT NULL, checksum INTEGER NOT NULL,
                        applied_from INTEGER NOT NULL DEFAULT 0, adjoint INTEGER NOT NULL DEFAULT 0,
                        next_waits INTEGER NOT NULL DEFAULT 0, solver_iterations INTEGER,
                        solver_residual REAL, active_constraints INTEGER,
                        PRIMARY KEY (trial, axis));
CREATE TABLE signals(trial INTEGER NOT NULL, axis INTEGER NOT NULL, kind TEXT NOT NULL,
                     data BLOB NOT NULL, checksum INTEGER NOT NULL, PRIMARY KEY (trial, axis, kind));
CREATE TABLE events(id INTEGER PRIMARY KEY, at TEXT NOT NULL, kind TEXT NOT NULL, detail TEXT NOT NULL);
)sql";

// The checksum of a row: XXH3-64 over a tagged encoding of the table name, the key and the
// values. Doubles are hashed as the values SQLite gives back (a REAL column stores -0.0 as 0).
class Digest {
 public:
  explicit Digest(std::string_view table) { text(table); }
  Digest& integer(std::int64_t v) {
    buf_ += 'i';
    put(static_cast<std::uint64_t>(v));
    return *this;
  }
  Digest& real(double v) {
    if (v == 0.0) v = 0.0;
    std::uint64_t bits;
    std::memcpy(&bits, &v, 8);
    buf_ += 'r';
    put(bits);
    return *this;
  }
  Digest& optional_real(std::optional<double> v) {
    if (!v)
      buf_ += 'n';
    else
      real(*v);
    return *this;
  }
  Digest& text(std::string_view s) {
    buf_ += 's';
    put(s.size());
    buf_.append(s);
    return *this;
  }
  std::uint64_t value() const { return XXH3_64bits(buf_.data(), buf_.size()); }
  /// The checksum of the row with these bytes (a blob) after the key.
  std::uint64_t with_bytes(const void* data, std::size_t bytes) {
    integer(static_cast<std::int64_t>(bytes));
    return XXH3_64bits_withSeed(data, bytes, value());
  }

 private:
  void put(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) buf_ += static_cast<char>((v >> (8 * i)) & 0xff);
  }
  std::string buf_;
};

std::int64_t stored(std::uint64_t checksum) { return static_cast<std::int64_t>(checksum); }

std::uint64_t job_checksum(std::string_view source, std::string_view yaml) {
  return Digest("job").text(source).text(yaml).value();
}

// Schema 3's columns (trials.pruned, trial_axes.applied_from) enter a checksum only when they
// are not 0, their default: a schema-2 row has the same checksum in schema 3, so the migration
// adds the columns and rewrites no row.
std::uint64_t trial_checksum(const TrialInfo& t) {
  Digest d("trials");
  d.integer(t.trial)
      .integer(t.iteration)
      .integer(t.abandoned)
      .integer(t.forced)
      .integer(static_cast<std::int64_t>(t.measured_hash))
      .text(t.recorded_at);
  if (t.pruned) d.text("pruned").integer(1);
  return d.value();
}

std::uint64_t head_checksum(std::int64_t samples, std::int64_t axes, std::int64_t trials,
                            std::uint64_t digest) {
  return Digest("head")
      .integer(samples)
      .integer(axes)
      .integer(trials)
      .integer(static_cast<std::int64_t>(digest))
      .value();
}

// The chained checksum of the trial rows: each row's checksum folded into the last.
constexpr std::uint64_t empty_digest = 0x696c632d74726961ULL;  // "ilc-tria"
std::uint64_t chain(std::uint64_t digest, std::uint64_t row_checksum) {
  return XXH3_64bits_withSeed(&row_checksum, sizeof row_checksum, digest);
}

// A store never holds more samples than this (a bound that keeps n * n * 8 in 64 bits).
constexpr std::int64_t max_samples = std::int64_t{1} << 28;

void configure(Database& db, bool read_only) {
  if (!read_only) {
    db.exec("PRAGMA journal_mode=DELETE");
    db.exec("PRAGMA synchronous=FULL");
  }
  db.exec("PRAGMA foreign_keys=ON");
  if (read_only) {
    db.exec("PRAGMA cache_size=-65536");
    // Large signals are read straight from the mapped file instead of page by page.
    db.exec("PRAGMA mmap_size=4294967296");
  } else {
    db.exec("PRAGMA cache_size=-4096");
    db.exec("PRAGMA mmap_size=0");
  }
}

// A hot journal (left by an update killed during its commit) is rolled back by the first opener
// that can write; a read-only connection cannot, and SQLite then refuses to read. So before a
// read-only open, when there is a journal and we may write the store and its directory, one
// read-write connection reads the schema: SQLite rolls a hot journal back and leaves the journal
// of a live transaction alone. Any error is left to the read-only open to report.
void recover_hot_journal(const std::filesystem::path& path) {
  std::error_code ec;
  const auto journal = std::filesystem::path(path.string() + "-journal");
  const auto dir = path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
  if (std::filesystem::file_size(journal, ec) == 0 || ec) return;
  if (::access(path.c_str(), W_OK) != 0 || ::access(dir.c_str(), W_OK) != 0) return;
  try {
    Database rw(path, Database::Mode::read_write);
    rw.exec("SELECT count(*) FROM sqlite_master");
  } catch (const Failure&) {
  }
}

std::filesystem::path checked_existing(const std::filesystem::path& path, Store::Access access) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw InputError(path.string() + ": no such store, expected a store created by 'ilc init'");
  if (std::filesystem::is_directory(path, ec))
    throw InputError(path.string() +
                     ": is a directory, expected a store file created by 'ilc init'");
  if (access == Store::Access::read_only) {
    if (::access(path.c_str(), R_OK) != 0)
      throw InputError(path.string() + ": cannot open the store for reading (" +
                       std::strerror(errno) + ")");
    recover_hot_journal(path);
  } else if (::access(path.c_str(), R_OK | W_OK) != 0) {
    throw InputError(path.string() + ": cannot open the store for reading and writing (" +
                     std::strerror(errno) + ")");
  }
  return path;
}

// The first 100 bytes of the file (the SQLite header), as far as they exist.
std::string raw_header(const std::string& path) {
  std::string out(100, '\0');
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return {};
  std::size_t got = 0;
  while (got < out.size()) {
    ssize_t r = ::read(fd, out.data() + got, out.size() - got);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    got += static_cast<std::size_t>(r);
  }
  ::close(fd);
  out.resize(got);
  return out;
}

std::uint32_t big_endian_u32(const std::string& bytes, std::size_t at) {
  if (bytes.size() < at + 4) return 0;
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(bytes[at + i]);
  return v;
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
                   const std::vector<Eigen::VectorXd>& references, Eigen::Index samples) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec))
    throw InputError(path.string() +
                     ": the store exists already, expected a new file name (or remove it)");
  if (samples < 2 || samples > max_samples)
    throw Failure(path.string() + ": cannot create a store of " + std::to_string(samples) +
                  " samples, expected 2.." + std::to_string(max_samples));
  for (std::size_t a = 0; a < references.size(); ++a)
    if (references[a].size() != 0 && references[a].size() != samples)
      throw Failure(path.string() + ": the reference of axis " + axis_names.at(a) + " has " +
                    std::to_string(references[a].size()) + " samples, expected " +
                    std::to_string(samples));
  auto dir = path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
  std::string name = path.filename().string();
  name.insert(0, 1, '.');
  name += ".init-" + std::to_string(::getpid());
  std::string tmp = (dir / name).string();
  ::unlink(tmp.c_str());
  try {
    {
      Database db(tmp, Database::Mode::create);
      db.exec("PRAGMA page_size=16384");
      configure(db, false);
      db.exec("BEGIN IMMEDIATE");
      db.exec(schema_sql);
      db.exec("PRAGMA application_id=" + std::to_string(application_id));
      db.exec("PRAGMA user_version=" + std::to_string(schema_version));
      auto meta = db.prepare("INSERT INTO meta(key, value) VALUES (?, ?)");
      meta.bind(1, std::string_view("schema_version"))
          .bind(2, std::to_string(schema_version))
          .run();
      meta.bind(1, std::string_view("created_by"))
          .bind(2, std::string_view("ilc " ILC_APP_VERSION))
          .run();
      meta.bind(1, std::string_view("created_at")).bind(2, now_utc()).run();
      const auto axes = static_cast<std::int64_t>(axis_names.size());
      db.prepare(
            "INSERT INTO head(id, samples, axes, trials, digest, checksum) VALUES (1, ?, ?, 0, ?, "
            "?)")
          .bind(1, static_cast<std::int64_t>(samples))
          .bind(2, axes)
          .bind(3, stored(empty_digest))
          .bind(4, stored(head_checksum(samples, axes, 0, empty_digest)))
          .run();
      db.prepare("INSERT INTO job(id, source, yaml, checksum) VALUES (1, ?, ?, ?)")
          .bind(1, job_source)
          .bind(2, job_yaml)
          .bind(3, stored(job_checksum(job_source, job_yaml)))
          .run();
      auto ax = db.prepare(
          "INSERT INTO axes(axis, name, algorithm, reference, checksum) VALUES (?, ?, ?, ?, ?)");
      for (std::size_t a = 0; a < axis_names.size(); ++a) {
        const auto axis = static_cast<std::int64_t>(a);
        ax.bind(1, axis).bind(2, axis_names[a]).bind(3, algorithms[a]);
        Digest d = std::move(Digest("axes").integer(axis).text(axis_names[a]).text(algorithms[a]));
        std::vector<unsigned char> bytes;
        if (a < references.size() && references[a].size() > 0) {
          bytes = to_little_endian(references[a].data(),
                                   static_cast<std::size_t>(references[a].size()));
          ax.bind_blob(4, bytes.data(), bytes.size());
          ax.bind(5, stored(d.integer(1).with_bytes(bytes.data(), bytes.size())));
        } else {
          ax.bind_null(4);
          ax.bind(5, stored(d.integer(0).value()));
        }
        ax.run();
      }
      db.exec("INSERT INTO events(at, kind, detail) VALUES ('" + now_utc() +
              "', 'init', 'store created')");
      db.exec("COMMIT");
    }
    // Move into place without replacing a file that appeared meanwhile.
    if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, path.c_str(), RENAME_NOREPLACE) != 0) {
      int err = errno;
      if (err == EEXIST)
        throw InputError(path.string() +
                         ": the store exists already, expected a new file name (or remove it)");
      throw Failure(path.string() + ": cannot move the new store into place (" +
                    std::strerror(err) + ")");
    }
    sync_directory(dir);
  } catch (...) {
    ::unlink(tmp.c_str());
    ::unlink((tmp + "-journal").c_str());
    throw;
  }
}

Store::Store(const std::filesystem::path& path, Access access,
             const std::function<void()>& before_migration_commit)
    : path_(path.string()),
      db_(checked_existing(path, access),
          access == Access::read_only ? Database::Mode::read_only : Database::Mode::read_write) {
  check_identity();
  configure(db_, access == Access::read_only);
  // A store that is changed commits by truncating its rollback journal to zero length instead
  // of deleting it. With synchronous=FULL SQLite fsyncs the truncated journal before COMMIT
  // returns (DELETE mode does not sync the directory after the unlink, so a power loss could
  // bring a deleted journal back and roll a committed trial back after its output was in
  // place); and no journal file is created, fsync'ed into the directory and unlinked every
  // update. An empty journal is not hot: readers and the hot-journal recovery ignore it. (Not
  // for create(): its temporary file is renamed, and its journal would be left behind.)
  if (access == Access::read_write) db_.exec("PRAGMA journal_mode=TRUNCATE");
  if (version_ < schema_version && access == Access::read_write) migrate(before_migration_commit);
  struct stat st {};
  if (access == Access::read_write && ::stat(path_.c_str(), &st) == 0) {
    device_ = static_cast<std::uint64_t>(st.st_dev);
    inode_ = static_cast<std::uint64_t>(st.st_ino);
  }
  const Head head = read_head();
  samples_ = static_cast<Eigen::Index>(head.samples);
  axes_ = static_cast<int>(head.axes);
  load_axes();
}

void Store::damaged(const std::string& what) const {
  throw Failure(path_ + ": the store is damaged: " + what + "; nothing was written");
}

// Decides between "not an ilc store" (exit 2: the user named the wrong file) and "a damaged
// ilc store" (exit 1): a file is an ilc store when its header carries the ilc application id or
// its schema has the store's tables, even if SQLite cannot read it any more.
void Store::check_identity() {
  const std::string header = raw_header(path_);
  const bool raw_id = big_endian_u32(header, 68) == static_cast<std::uint32_t>(application_id);
  auto not_store = [&](const std::string& why) {
    throw InputError(path_ + ": not an ilc store (" + why +
                     "), expected a store created by 'ilc init'");
  };
  // A PRAGMA reads the header (and rolls a hot journal back first).
  auto pragma = [&](const char* sql, std::int64_t& value) {
    sqlite3_stmt* st = nullptr;
    int rc = sqlite3_prepare_v2(db_.handle(), sql, -1, &st, nullptr);
    if (rc == SQLITE_OK) rc = sqlite3_step(st);
    const bool ok = rc == SQLITE_ROW;
    if (ok) value = sqlite3_column_int64(st, 0);
    const std::string msg = ok ? std::string() : std::string(sqlite3_errmsg(db_.handle()));
    const int code = sqlite3_extended_errcode(db_.handle());
    sqlite3_finalize(st);
    if (ok) return;
    if (code == SQLITE_READONLY_ROLLBACK)
      throw Failure(
          path_ +
          ": the store has an interrupted update (a hot journal) that a read-only open cannot roll "
          "back; run 'ilc update' or 'ilc rollback' on it with write access first");
    if (raw_id) damaged("SQLite cannot read it (" + msg + ")");
    not_store(msg);
  };
  std::int64_t app = 0, version = 0;
  pragma("PRAGMA application_id", app);
  pragma("PRAGMA user_version", version);
  auto has_store_tables = [&] {
    sqlite3_stmt* st = nullptr;
    int found = 0;
    if (sqlite3_prepare_v2(db_.handle(),
                           "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name IN "
                           "('trials', 'trial_axes', 'signals')",
                           -1, &st, nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      found = sqlite3_column_int(st, 0);
    sqlite3_finalize(st);
    return found == 3;
  };
  if (app != application_id) {
    if (has_store_tables())
      damaged("the application id in its header is " + std::to_string(app) + ", expected " +
              std::to_string(application_id));
    not_store(app == 0 ? "an SQLite file without the ilc application id"
                       : "an SQLite file of another application");
  }
  if (version == schema_version) return;
  version_ = static_cast<int>(version);
  // Another version: believed only when the meta table says the same (a flipped header byte is
  // damage, not a version).
  std::optional<std::int64_t> meta_version;
  {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_.handle(), "SELECT value FROM meta WHERE key = 'schema_version'", -1,
                           &st, nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW) {
      const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
      if (text && std::to_string(version) == text) meta_version = version;
    }
    sqlite3_finalize(st);
  }
  if (!meta_version)
    damaged("the schema version in its header is " + std::to_string(version) +
            " and its meta table disagrees");
  if (version > schema_version)
    throw InputError(path_ + ": store schema version " + std::to_string(version) +
                     " was written by a newer ilc, expected version " +
                     std::to_string(schema_version) + " or older (upgrade ilc)");
  if (version == 2 || version == 3) return;  // read as it is, migrated by the first read-write open
  throw InputError(path_ + ": store schema version " + std::to_string(version) +
                   " was written by an older ilc without checksums, expected version 2 to " +
                   std::to_string(schema_version) +
                   " (this ilc does not migrate it: read it with the older ilc, or start a new "
                   "store with 'ilc init')");
}

// Schema 2 -> 3 -> 4 in one transaction: columns with default 0 or NULL, which the checksums
// leave out at their default (trial_checksum, AxisRow::checksum), so no row is rewritten; then
// the version in the header and in meta. A crash before the commit leaves the old store as it
// was (the journal rolls it back), and the next read-write open migrates again.
void Store::migrate(const std::function<void()>& before_commit) {
  db_.exec("BEGIN IMMEDIATE");
  try {
    std::int64_t version = 0;
    {
      auto st = db_.prepare("PRAGMA user_version");
      if (st.step()) version = st.integer(0);
    }
    const std::int64_t from = version;
    std::string what;
    if (version == 2) {  // not migrated meanwhile by another process
      db_.exec("ALTER TABLE trials ADD COLUMN pruned INTEGER NOT NULL DEFAULT 0");
      db_.exec("ALTER TABLE trial_axes ADD COLUMN applied_from INTEGER NOT NULL DEFAULT 0");
      what = "applied inputs stored once, prune";
      version = 3;
    }
    if (version == 3) {
      db_.exec("ALTER TABLE trial_axes ADD COLUMN adjoint INTEGER NOT NULL DEFAULT 0");
      db_.exec("ALTER TABLE trial_axes ADD COLUMN next_waits INTEGER NOT NULL DEFAULT 0");
      db_.exec("ALTER TABLE trial_axes ADD COLUMN solver_iterations INTEGER");
      db_.exec("ALTER TABLE trial_axes ADD COLUMN solver_residual REAL");
      db_.exec("ALTER TABLE trial_axes ADD COLUMN active_constraints INTEGER");
      what += std::string(what.empty() ? "" : "; ") +
              "model-free adjoint trials and their waiting state, the QP solver's report";
      version = 4;
    }
    if (from != version) {
      // One event for the whole migration.
      add_event("migrate", "schema " + std::to_string(from) + " to " + std::to_string(version) +
                               " (" + what + ")");
      db_.exec("UPDATE meta SET value = '" + std::to_string(version) +
               "' WHERE key = 'schema_version'");
      if (sqlite3_changes(db_.handle()) != 1) damaged("its meta table has no schema version");
      db_.exec("PRAGMA user_version=" + std::to_string(version));
    }
    if (before_commit) before_commit();
    db_.exec("COMMIT");
  } catch (...) {
    rollback_transaction();
    throw;
  }
  version_ = schema_version;
}

Store::Head Store::read_head() {
  auto st = db_.prepare("SELECT samples, axes, trials, digest, checksum FROM head WHERE id = 1");
  if (!st.step()) damaged("its head row is missing");
  Head h;
  h.samples = st.integer(0);
  h.axes = st.integer(1);
  h.trials = st.integer(2);
  h.digest = static_cast<std::uint64_t>(st.integer(3));
  if (static_cast<std::uint64_t>(st.integer(4)) !=
      head_checksum(h.samples, h.axes, h.trials, h.digest))
    damaged("its head row (samples, axes, trials) fails its checksum");
  if (h.samples < 2 || h.samples > max_samples || h.axes < 1 || h.axes > 100000 || h.trials < 0)
    damaged("its head row holds " + std::to_string(h.samples) + " samples, " +
            std::to_string(h.axes) + " axes");
  return h;
}

void Store::write_head(const Head& h) {
  db_.prepare("UPDATE head SET trials = ?, digest = ?, checksum = ? WHERE id = 1")
      .bind(1, h.trials)
      .bind(2, stored(h.digest))
      .bind(3, stored(head_checksum(h.samples, h.axes, h.trials, h.digest)))
      .run();
  if (sqlite3_changes(db_.handle()) != 1) damaged("its head row is missing");
}

void Store::load_axes() {
  axis_names_.assign(static_cast<std::size_t>(axes_), std::string());
  references_.assign(static_cast<std::size_t>(axes_), Eigen::VectorXd());
  std::vector<bool> seen(static_cast<std::size_t>(axes_), false);
  const auto bytes = static_cast<std::size_t>(samples_) * 8;
  auto st = db_.prepare(
      "SELECT axis, name, algorithm, reference, typeof(reference), checksum FROM axes ORDER BY "
      "axis");
  while (st.step()) {
    const std::int64_t axis = st.integer(0);
    if (axis < 0 || axis >= axes_ || seen[static_cast<std::size_t>(axis)])
      damaged("axis row " + std::to_string(axis) + " is out of range or repeated (" +
              std::to_string(axes_) + " axes)");
    const auto a = static_cast<std::size_t>(axis);
    seen[a] = true;
    axis_names_[a] = st.text(1);
    const std::string algorithm = st.text(2);
    const std::string type = st.text(4);
    const std::string label =
        "axis " + std::to_string(axis) + " (" + escape_for_message(axis_names_[a]) + ")";
    Digest d = std::move(Digest("axes").integer(axis).text(axis_names_[a]).text(algorithm));
    std::uint64_t sum = 0;
    if (type == "null") {
      sum = d.integer(0).value();
    } else {
      if (type != "blob" || st.blob_bytes(3) != bytes)
        damaged(label + ": its reference is a " + type + " of " + std::to_string(st.blob_bytes(3)) +
                " bytes, expected " + std::to_string(bytes) + " bytes (" +
                std::to_string(samples_) + " doubles)");
      sum = d.integer(1).with_bytes(st.blob(3), bytes);
      references_[a].resize(samples_);
      from_little_endian(st.blob(3), bytes, references_[a].data());
    }
    if (static_cast<std::uint64_t>(st.integer(5)) != sum)
      damaged(label + ": its row fails its checksum");
  }
  for (std::size_t a = 0; a < seen.size(); ++a)
    if (!seen[a]) damaged("axis " + std::to_string(a) + " is missing");
}

std::string Store::job_yaml() {
  auto st = db_.prepare("SELECT source, yaml, checksum FROM job WHERE id = 1");
  if (!st.step()) damaged("it has no job");
  std::string source = st.text(0), yaml = st.text(1);
  if (static_cast<std::uint64_t>(st.integer(2)) != job_checksum(source, yaml))
    damaged("the job text fails its checksum");
  return yaml;
}

std::string Store::job_source() {
  auto st = db_.prepare("SELECT source, yaml, checksum FROM job WHERE id = 1");
  if (!st.step()) damaged("it has no job");
  std::string source = st.text(0), yaml = st.text(1);
  if (static_cast<std::uint64_t>(st.integer(2)) != job_checksum(source, yaml))
    damaged("the job text fails its checksum");
  return source;
}

std::vector<Eigen::VectorXd> Store::references() { return references_; }

void Store::begin() {
  db_.exec("BEGIN IMMEDIATE");
  forget_written();
}
void Store::commit() {
  forget_written();
  db_.exec("COMMIT");
}
void Store::rollback_transaction() {
  forget_written();
  if (!sqlite3_get_autocommit(db_.handle()))
    sqlite3_exec(db_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Store::forget_written() {
  measured_trial_ = 0;
  measured_sums_.clear();
  signals_written_.clear();
  applied_written_.clear();
}

void Store::start_writeback() const {
  if (inode_ == 0) return;
  // SQLite's own descriptor of the store, found by device and inode among the process's open
  // descriptors: opening and closing another descriptor of the file would drop the POSIX locks
  // that SQLite holds on it. Nothing happens when none is found (a hint only).
  DIR* dir = ::opendir("/proc/self/fd");
  if (!dir) return;
  const int own = ::dirfd(dir);
  while (const dirent* e = ::readdir(dir)) {
    char* end = nullptr;
    const long fd = std::strtol(e->d_name, &end, 10);
    if (end == e->d_name || *end != '\0' || fd == own) continue;
    struct stat st {};
    if (::fstat(static_cast<int>(fd), &st) == 0 && S_ISREG(st.st_mode) &&
        static_cast<std::uint64_t>(st.st_dev) == device_ &&
        static_cast<std::uint64_t>(st.st_ino) == inode_) {
      // offset 0, nbytes 0: the whole file; pages under writeback already are left alone.
      ::sync_file_range(static_cast<int>(fd), 0, 0, SYNC_FILE_RANGE_WRITE);
      break;
    }
  }
  ::closedir(dir);
}

std::vector<TrialInfo> Store::verified_trials() {
  std::vector<TrialInfo> out;
  auto st = db_.prepare(
      std::string("SELECT trial, iteration, abandoned, forced, measured_hash, recorded_at, "
                  "checksum, ") +
      (version_ >= 3 ? "pruned" : "0") + " FROM trials ORDER BY trial");
  std::uint64_t digest = empty_digest;
  while (st.step()) {
    TrialInfo t;
    t.trial = st.integer(0);
    const std::int64_t iteration = st.integer(1), abandoned = st.integer(2), forced = st.integer(3);
    t.iteration = static_cast<long>(iteration);
    t.abandoned = abandoned != 0;
    t.forced = forced != 0;
    t.measured_hash = static_cast<std::uint64_t>(st.integer(4));
    t.recorded_at = st.text(5);
    const auto sum = static_cast<std::uint64_t>(st.integer(6));
    const std::int64_t pruned = st.integer(7);
    t.pruned = pruned != 0;
    if ((abandoned != 0 && abandoned != 1) || (forced != 0 && forced != 1) ||
        (pruned != 0 && pruned != 1) || sum != trial_checksum(t))
      damaged("the row of trial record " + std::to_string(t.trial) + " (iteration " +
              std::to_string(iteration) + ") fails its checksum");
    digest = chain(digest, sum);
    out.push_back(std::move(t));
  }
  const Head head = read_head();
  if (static_cast<std::int64_t>(out.size()) != head.trials || digest != head.digest)
    damaged("its list of trials (" + std::to_string(out.size()) +
            " rows) does not match the head row (" + std::to_string(head.trials) + " trials)");
  return out;
}

TrialInfo Store::verified_trial(std::int64_t trial) {
  for (auto& t : verified_trials())
    if (t.trial == trial) return t;
  damaged("trial record " + std::to_string(trial) + " is missing");
}

std::optional<TrialInfo> Store::last_active_trial() {
  auto all = verified_trials();
  for (auto it = all.rbegin(); it != all.rend(); ++it)
    if (!it->abandoned) return *it;
  return std::nullopt;
}

std::vector<TrialInfo> Store::trials() { return verified_trials(); }

std::optional<TrialInfo> Store::trial_at(long iteration) {
  std::optional<TrialInfo> found;
  for (auto& t : verified_trials()) {
    if (t.iteration != iteration) continue;
    // Active first, then the latest record.
    if (!found || (found->abandoned && !t.abandoned) || (found->abandoned == t.abandoned))
      found = t;
  }
  return found;
}

std::optional<TrialInfo> Store::find_measured(std::uint64_t hash,
                                              const std::vector<Eigen::VectorXd>& measured) {
  if (static_cast<int>(measured.size()) != axes_) return std::nullopt;
  auto all = verified_trials();
  for (auto it = all.rbegin(); it != all.rend(); ++it) {
    if (it->abandoned || it->measured_hash != hash) continue;
    // A pruned trial's signals are gone: its hash alone decides (64 bits; --force overrides).
    if (it->pruned) return *it;
    bool same = true;
    for (int a = 0; a < axes_ && same; ++a) {
      const Eigen::VectorXd& m = measured[static_cast<std::size_t>(a)];
      if (m.size() != samples_) return std::nullopt;
      const Eigen::VectorXd v =
          signal(*it, a, "measured", static_cast<std::size_t>(samples_) * 8, false);
      same = std::memcmp(v.data(), m.data(), static_cast<std::size_t>(samples_) * 8) == 0;
    }
    if (same) return *it;
  }
  return std::nullopt;
}

std::string Store::where(const TrialInfo& t, int axis) const {
  std::string s =
      "trial " + std::to_string(t.iteration) + " (record " + std::to_string(t.trial) + ")";
  if (axis >= 0 && axis < axes_)
    s += ", axis " + escape_for_message(axis_names_[static_cast<std::size_t>(axis)]);
  else if (axis >= 0)
    s += ", axis " + std::to_string(axis);
  return s;
}

Eigen::VectorXd Store::signal(const TrialInfo& t, int axis, const char* kind,
                              std::size_t expected_bytes, bool zero_allowed) {
  auto st = db_.prepare(
      "SELECT rowid, typeof(data), length(data), checksum FROM signals WHERE trial = ? AND axis = "
      "? AND kind = ?");
  st.bind(1, t.trial).bind(2, static_cast<std::int64_t>(axis)).bind(3, std::string_view(kind));
  if (!st.step()) damaged(where(t, axis) + ": signal '" + kind + "' is missing");
  const std::int64_t rowid = st.integer(0);
  const std::string type = st.text(1);
  const std::int64_t length = st.integer(2);
  const auto sum = static_cast<std::uint64_t>(st.integer(3));
  // The length is checked before anything is copied.
  const bool length_ok = length >= 0 && (static_cast<std::size_t>(length) == expected_bytes ||
                                         (zero_allowed && length == 0));
  if (type != "blob" || !length_ok)
    damaged(where(t, axis) + ": signal '" + kind + "' is a " + type + " of " +
            std::to_string(length) + " bytes, expected " + std::to_string(expected_bytes) +
            " bytes");
  const auto bytes = static_cast<std::size_t>(length);
  Eigen::VectorXd v(static_cast<Eigen::Index>(bytes / 8));
  if (bytes > 0) {
    // Incremental blob I/O reads straight into the vector, without SQLite's own copy.
    sqlite3_blob* blob = nullptr;
    if (sqlite3_blob_open(db_.handle(), "main", "signals", "data", rowid, 0, &blob) != SQLITE_OK) {
      sqlite3_blob_close(blob);
      db_.fail(where(t, axis) + ": cannot open signal '" + std::string(kind) + "'");
    }
    const bool size_ok = static_cast<std::size_t>(sqlite3_blob_bytes(blob)) == bytes;
    const int rc =
        size_ok ? sqlite3_blob_read(blob, v.data(), static_cast<int>(bytes), 0) : SQLITE_OK;
    sqlite3_blob_close(blob);
    if (!size_ok) damaged(where(t, axis) + ": signal '" + kind + "' changed its length");
    if (rc != SQLITE_OK)
      db_.fail(where(t, axis) + ": cannot read signal '" + std::string(kind) + "'");
  }
  const std::uint64_t expected =
      Digest("signals").integer(t.trial).integer(axis).text(kind).with_bytes(v.data(), bytes);
  if (sum != expected) damaged(where(t, axis) + ": signal '" + kind + "' fails its checksum");
  if constexpr (std::endian::native == std::endian::big)
    from_little_endian(v.data(), bytes, v.data());
  return v;
}

std::uint64_t Store::put_signal(std::int64_t trial, int axis, const char* kind,
                                const Eigen::VectorXd& v) {
  auto st =
      db_.prepare("INSERT INTO signals(trial, axis, kind, data, checksum) VALUES (?, ?, ?, ?, ?)");
  st.bind(1, trial).bind(2, static_cast<std::int64_t>(axis)).bind(3, std::string_view(kind));
  Digest d = std::move(Digest("signals").integer(trial).integer(axis).text(kind));
  std::vector<unsigned char> swapped;
  const void* data = v.data();
  const std::size_t bytes = static_cast<std::size_t>(v.size()) * 8;
  if constexpr (std::endian::native == std::endian::big) {
    swapped = to_little_endian(v.data(), static_cast<std::size_t>(v.size()));
    data = swapped.data();
  }
  st.bind_blob(4, data, bytes);
  const std::uint64_t sum = d.with_bytes(data, bytes);
  st.bind(5, stored(sum));
  st.run();
  // A large signal's pages (spilled to the file beyond the 4 MB page cache) start to go to
  // the disk now instead of in the commit's fsync.
  if (bytes >= (std::size_t{1} << 20)) start_writeback();
  return sum;
}

std::int64_t Store::next_trial() {
  auto st = db_.prepare("SELECT coalesce(max(trial), 0) + 1 FROM trials");
  st.step();
  return st.integer(0);
}

void Store::record_measured(const std::vector<Eigen::VectorXd>& measured) {
  if (static_cast<int>(measured.size()) != axes_)
    throw Failure(path_ + ": cannot record the measured signals of " +
                  std::to_string(measured.size()) + " axes, the store has " +
                  std::to_string(axes_) + "; nothing recorded");
  for (std::size_t i = 0; i < measured.size(); ++i)
    if (measured[i].size() != samples_)
      throw Failure(path_ + ": axis " + escape_for_message(axis_names_[i]) + ": measured has " +
                    std::to_string(measured[i].size()) + " samples, expected " +
                    std::to_string(samples_) + "; nothing recorded");
  const std::int64_t trial = next_trial();
  measured_sums_.clear();
  for (std::size_t i = 0; i < measured.size(); ++i)
    measured_sums_.push_back(put_signal(trial, static_cast<int>(i), "measured", measured[i]));
  measured_trial_ = trial;
}

// One row of trial_axes with its checksum.
struct Store::AxisRow {
  std::int64_t trial = 0, axis = 0;
  std::optional<double> kappa, p, r_delta;
  double norm_inf = 0.0, norm_2 = 0.0;
  std::int64_t clipped = 0, diverging = 0, growth = 0, next_iteration = 0;
  double next_p = 0.0;
  std::int64_t next_P_rows = 0;
  std::int64_t applied_from = 0;  ///< schema 3; 0: the applied input is stored itself
  // Schema 4.
  std::int64_t adjoint = 0;     ///< 1: the model-free adjoint trial of its iteration
  std::int64_t next_waits = 0;  ///< 1: the next state waits for an adjoint trial (nominal_u/z)
  std::optional<double> solver_iterations, solver_residual, active_constraints;  ///< QP solver

  std::uint64_t checksum() const {
    Digest d("trial_axes");
    d.integer(trial)
        .integer(axis)
        .optional_real(kappa)
        .optional_real(p)
        .optional_real(r_delta)
        .real(norm_inf)
        .real(norm_2)
        .integer(clipped)
        .integer(diverging)
        .integer(growth)
        .integer(next_iteration)
        .real(next_p)
        .integer(next_P_rows);
    if (applied_from != 0) d.text("applied_from").integer(applied_from);
    // Schema 4's columns, each only when not at its default (0, NULL).
    if (adjoint != 0) d.text("adjoint").integer(adjoint);
    if (next_waits != 0) d.text("next_waits").integer(next_waits);
    if (solver_iterations) d.text("solver_iterations").real(*solver_iterations);
    if (solver_residual) d.text("solver_residual").real(*solver_residual);
    if (active_constraints) d.text("active_constraints").real(*active_constraints);
    return d.value();
  }
  /// The SELECT of every column, for a store of this schema version.
  static std::string columns(int version) {
    return std::string(
               "SELECT trial, axis, kappa, p, r_delta, norm_inf, norm_2, clipped, diverging, "
               "growth, next_iteration, next_p, next_P_rows, checksum, ") +
           (version >= 3 ? "applied_from" : "0") +
           (version >= 4 ? ", adjoint, next_waits, solver_iterations, solver_residual, "
                           "active_constraints"
                         : ", 0, 0, NULL, NULL, NULL") +
           " FROM trial_axes ";
  }
  /// The row at the statement's current position; false when its checksum does not match.
  bool read(const Statement& st) {
    trial = st.integer(0);
    axis = st.integer(1);
    kappa = st.optional_real(2);
    p = st.optional_real(3);
    r_delta = st.optional_real(4);
    norm_inf = st.real(5);
    norm_2 = st.real(6);
    clipped = st.integer(7);
    diverging = st.integer(8);
    growth = st.integer(9);
    next_iteration = st.integer(10);
    next_p = st.real(11);
    next_P_rows = st.integer(12);
    applied_from = st.integer(14);
    adjoint = st.integer(15);
    next_waits = st.integer(16);
    solver_iterations = st.optional_real(17);
    solver_residual = st.optional_real(18);
    active_constraints = st.optional_real(19);
    auto count_ok = [](const std::optional<double>& v) {
      return !v || (*v >= 0 && *v <= 9.0e15 && *v == std::floor(*v));
    };
    return static_cast<std::uint64_t>(st.integer(13)) == checksum() && applied_from >= 0 &&
           (clipped == 0 || clipped == 1) && (diverging == 0 || diverging == 1) &&
           (adjoint == 0 || adjoint == 1) && (next_waits == 0 || next_waits == 1) &&
           count_ok(solver_iterations) && count_ok(active_constraints);
  }
};

Eigen::VectorXd Store::output_of(std::int64_t trial, int axis, const TrialInfo& by) {
  const TrialInfo info = verified_trial(trial);
  if (info.trial >= by.trial || info.pruned)
    damaged(where(by, axis) + ": its applied input refers to trial record " +
            std::to_string(trial) + ", which " +
            (info.pruned ? std::string("was pruned") : std::string("is not an earlier trial")));
  auto st = db_.prepare(AxisRow::columns(version_) + "WHERE trial = ? AND axis = ?");
  st.bind(1, trial).bind(2, static_cast<std::int64_t>(axis));
  AxisRow row;
  if (!st.step()) damaged(where(info, axis) + ": its learning state is missing");
  if (!row.read(st)) damaged(where(info, axis) + ": its learning state fails its checksum");
  return signal(info, axis, row.clipped ? "output" : "u", static_cast<std::size_t>(samples_) * 8,
                false);
}

std::vector<AxisRecord> Store::load(std::int64_t trial, int axes, bool signals) {
  const TrialInfo info = verified_trial(trial);
  std::vector<AxisRecord> out = rows_of(info, axes);
  const auto n_bytes = static_cast<std::size_t>(samples_) * 8;
  for (std::size_t a = 0; a < out.size(); ++a) {
    AxisRecord& r = out[a];
    const int axis = static_cast<int>(a);
    load_state(info, axis, r);
    if (signals) {
      r.measured = signal(info, axis, "measured", n_bytes, false);
      r.applied = r.applied_from ? output_of(r.applied_from, axis, info)
                                 : signal(info, axis, "applied", n_bytes, false);
    }
  }
  return out;
}

void Store::load_state(const TrialInfo& info, int axis, AxisRecord& r) {
  if (!r.state_pending)
    throw Failure(path_ + ": " + where(info, axis) + ": its learning state is loaded already");
  const auto n_bytes = static_cast<std::size_t>(samples_) * 8;
  r.next.u = signal(info, axis, "u", n_bytes, false);
  r.next.z_hat = signal(info, axis, "z_hat", n_bytes, true);
  if (r.pending_P_rows > 0) {
    const auto P_rows = static_cast<Eigen::Index>(r.pending_P_rows);
    Eigen::VectorXd flat =
        signal(info, axis, "P", n_bytes * static_cast<std::size_t>(P_rows), false);
    r.next.P = Eigen::Map<Eigen::MatrixXd>(flat.data(), P_rows, P_rows);
  }
  if (r.pending_waits) {
    r.next.nominal_u = signal(info, axis, "nominal_u", n_bytes, false);
    r.next.nominal_z = signal(info, axis, "nominal_z", n_bytes, false);
  }
  r.output = r.clipped ? signal(info, axis, "output", n_bytes, false) : r.next.u;
  r.state_pending = false;
}

std::vector<AxisRecord> Store::load_rows(std::int64_t trial, int axes) {
  return rows_of(verified_trial(trial), axes);
}

std::vector<AxisRecord> Store::rows_of(const TrialInfo& info, int axes) {
  const std::int64_t trial = info.trial;
  if (info.pruned)
    throw InputError(path_ + ": " + where(info, -1) +
                     ": its signals were pruned ('ilc prune'), expected a trial whose signals "
                     "are kept (see 'ilc history')");
  if (axes != axes_)
    damaged("it has " + std::to_string(axes_) + " axes, the job " + std::to_string(axes));
  std::vector<AxisRecord> out(static_cast<std::size_t>(axes));
  std::vector<bool> seen(static_cast<std::size_t>(axes), false);
  auto st = db_.prepare(AxisRow::columns(version_) + "WHERE trial = ? ORDER BY axis");
  st.bind(1, trial);
  while (st.step()) {
    AxisRow row;
    const bool ok = row.read(st);
    if (row.trial != trial || row.axis < 0 || row.axis >= axes ||
        seen[static_cast<std::size_t>(row.axis)])
      damaged(where(info, -1) + ": axis row " + std::to_string(row.axis) +
              " is out of range or repeated");
    const int axis = static_cast<int>(row.axis);
    if (!ok)
      damaged(where(info, axis) +
              ": its learning state (iteration, p, growth, report) fails its checksum");
    if (row.next_P_rows != 0 && row.next_P_rows != samples_)
      damaged(where(info, axis) + ": P has " + std::to_string(row.next_P_rows) +
              " rows, expected 0 or " + std::to_string(samples_));
    seen[static_cast<std::size_t>(axis)] = true;
    AxisRecord& r = out[static_cast<std::size_t>(axis)];
    r.report.iteration = info.iteration;
    r.report.kappa = row.kappa;
    r.report.p = row.p;
    r.report.r_delta = row.r_delta;
    r.report.norm_inf = row.norm_inf;
    r.report.norm_2 = row.norm_2;
    r.report.adjoint_trial = row.adjoint != 0;
    if (row.solver_iterations)
      r.report.solver_iterations = static_cast<long>(*row.solver_iterations);
    r.report.solver_residual = row.solver_residual;
    if (row.active_constraints)
      r.report.active_constraints = static_cast<long>(*row.active_constraints);
    r.clipped = row.clipped != 0;
    r.diverging = row.diverging != 0;
    r.growth = static_cast<int>(row.growth);
    r.next.iteration = static_cast<long>(row.next_iteration);
    r.next.p = row.next_p;
    r.applied_from = row.applied_from;
    r.state_pending = true;
    r.pending_P_rows = row.next_P_rows;
    r.pending_waits = row.next_waits != 0;
  }
  for (std::size_t a = 0; a < seen.size(); ++a)
    if (!seen[a]) damaged(where(info, static_cast<int>(a)) + ": its learning state is missing");
  return out;
}

void Store::put_axis_signals(std::int64_t trial, int axis, const AxisRecord& r) {
  if (r.applied_from == 0) put_signal(trial, axis, "applied", r.applied);
  put_signal(trial, axis, "u", r.next.u);
  put_signal(trial, axis, "z_hat", r.next.z_hat);
  if (r.next.P.size() > 0) {
    Eigen::VectorXd flat = Eigen::Map<const Eigen::VectorXd>(r.next.P.data(), r.next.P.size());
    put_signal(trial, axis, "P", flat);
  }
  if (r.clipped) put_signal(trial, axis, "output", r.output);
  if (r.next.nominal_u.size() != 0) {
    put_signal(trial, axis, "nominal_u", r.next.nominal_u);
    put_signal(trial, axis, "nominal_z", r.next.nominal_z);
  }
}

void Store::record_signals(std::size_t axis, const AxisRecord& r) {
  if (measured_trial_ == 0)
    throw Failure(path_ +
                  ": the signals of an axis are written ahead only after the measured "
                  "signals (record_measured); nothing recorded");
  if (axis >= static_cast<std::size_t>(axes_))
    throw Failure(path_ + ": cannot record the signals of axis " + std::to_string(axis) +
                  ", the store has " + std::to_string(axes_) + "; nothing recorded");
  check_record(axis, r, true);
  if (r.applied_from != 0 && (r.applied_from < 0 || r.applied_from >= measured_trial_))
    throw Failure(path_ + ": axis " + escape_for_message(axis_names_[axis]) +
                  ": the applied input refers to trial record " + std::to_string(r.applied_from) +
                  ", expected an earlier trial; nothing recorded");
  signals_written_.resize(static_cast<std::size_t>(axes_), false);
  applied_written_.resize(static_cast<std::size_t>(axes_), 0);
  put_axis_signals(measured_trial_, static_cast<int>(axis), r);
  signals_written_[axis] = true;
  applied_written_[axis] = r.applied_from;
}

// Everything is checked before the first row is written: SQLite would store NaN as NULL and a
// wrong length would be read back as damage.
void Store::check_record(std::size_t i, const AxisRecord& r, bool signals) const {
  auto refuse = [&](const std::string& what) {
    throw Failure(path_ + ": axis " + escape_for_message(axis_names_[i]) + ": " + what +
                  "; nothing recorded");
  };
  for (const auto& [name, v] :
       {std::pair<const char*, std::optional<double>>{"kappa", r.report.kappa},
        {"p", r.report.p},
        {"r_delta", r.report.r_delta},
        {"|z|_inf", r.report.norm_inf},
        {"|z|_2", r.report.norm_2},
        {"the next p", r.next.p},
        {"the solver residual", r.report.solver_residual}})
    if (v && std::isnan(*v)) refuse(std::string(name) + " is NaN, expected a number");
  if (!signals) return;
  // The applied input is not needed (and may be left empty) when it is kept by reference.
  for (const auto& [name, v] :
       {std::pair<const char*, const Eigen::VectorXd*>{"measured", &r.measured},
        {"applied", r.applied_from == 0 ? &r.applied : nullptr},
        {"u", &r.next.u},
        {"output", &r.output}})
    if (v && v->size() != samples_)
      refuse(std::string(name) + " has " + std::to_string(v->size()) + " samples, expected " +
             std::to_string(samples_));
  if (r.next.z_hat.size() != 0 && r.next.z_hat.size() != samples_)
    refuse("z_hat has " + std::to_string(r.next.z_hat.size()) + " samples, expected 0 or " +
           std::to_string(samples_));
  const bool waits = r.next.nominal_u.size() != 0 || r.next.nominal_z.size() != 0;
  if (waits && (r.next.nominal_u.size() != samples_ || r.next.nominal_z.size() != samples_))
    refuse("the waiting state has nominal_u of " + std::to_string(r.next.nominal_u.size()) +
           " and nominal_z of " + std::to_string(r.next.nominal_z.size()) +
           " samples, expected both of " + std::to_string(samples_));
  if (r.next.P.size() != 0 && (r.next.P.rows() != samples_ || r.next.P.cols() != samples_))
    refuse("P is " + std::to_string(r.next.P.rows()) + "x" + std::to_string(r.next.P.cols()) +
           ", expected " + std::to_string(samples_) + "x" + std::to_string(samples_));
  // A group's per-output gain (MimoKalmanIlc) has no column here yet: refused, not dropped.
  if (r.next.p_outputs.size() != 0)
    refuse("the state has p_outputs of " + std::to_string(r.next.p_outputs.size()) +
           " entries, expected none (the store does not hold a per-output gain yet)");
}

std::int64_t Store::record(long iteration, std::uint64_t measured_hash, bool forced,
                           const std::vector<AxisRecord>& axes) {
  if (static_cast<int>(axes.size()) != axes_)
    throw Failure(path_ + ": cannot record " + std::to_string(axes.size()) +
                  " axes, the store has " + std::to_string(axes_) + "; nothing recorded");
  for (std::size_t i = 0; i < axes.size(); ++i) {
    // The signals of an axis written ahead were checked by record_signals() and may be given
    // back by now; only its scalars are checked again.
    check_record(i, axes[i], !written_ahead(i));
    // Signals written ahead by record_signals() hold the applied input as this record does.
    if (written_ahead(i) && applied_written_[i] != axes[i].applied_from)
      throw Failure(path_ + ": axis " + escape_for_message(axis_names_[i]) +
                    ": the signals were written with the applied input " +
                    (applied_written_[i] ? "by reference" : "stored") + ", the record has it " +
                    (axes[i].applied_from ? "by reference" : "stored") + "; nothing recorded");
  }
  Head head = read_head();
  TrialInfo t;
  t.iteration = iteration;
  t.forced = forced;
  t.measured_hash = measured_hash;
  t.recorded_at = now_utc();
  // The rowid is chosen here, so that the row's checksum can cover it.
  t.trial = next_trial();
  // Measured signals written ahead by record_measured() belong to this very record.
  const bool measured_written = measured_trial_ != 0;
  if (measured_written && measured_trial_ != t.trial)
    throw Failure(path_ + ": the measured signals were written for trial record " +
                  std::to_string(measured_trial_) + ", the trial is record " +
                  std::to_string(t.trial) + "; nothing recorded");
  // An applied input kept by reference names an earlier trial whose output is stored.
  for (std::size_t i = 0; i < axes.size(); ++i) {
    const std::int64_t from = axes[i].applied_from;
    if (from == 0) continue;
    bool ok = from > 0 && from < t.trial;
    if (ok) {
      const TrialInfo f = verified_trial(from);
      ok = !f.pruned;
    }
    if (!ok)
      throw Failure(path_ + ": axis " + escape_for_message(axis_names_[i]) +
                    ": the applied input refers to trial record " + std::to_string(from) +
                    ", expected an earlier trial with its signals; nothing recorded");
  }
  const std::uint64_t trial_sum = trial_checksum(t);
  db_.prepare(
         "INSERT INTO trials(trial, iteration, abandoned, forced, measured_hash, recorded_at, "
         "checksum) VALUES (?, ?, 0, "
         "?, ?, ?, ?)")
      .bind(1, t.trial)
      .bind(2, static_cast<std::int64_t>(iteration))
      .bind(3, static_cast<std::int64_t>(forced))
      .bind(4, static_cast<std::int64_t>(measured_hash))
      .bind(5, t.recorded_at)
      .bind(6, stored(trial_sum))
      .run();
  head.trials += 1;
  head.digest = chain(head.digest, trial_sum);
  write_head(head);
  auto st = db_.prepare(
      "INSERT INTO trial_axes(trial, axis, kappa, p, r_delta, norm_inf, norm_2, clipped, "
      "diverging, growth, "
      "next_iteration, next_p, next_P_rows, checksum, applied_from, adjoint, next_waits, "
      "solver_iterations, solver_residual, active_constraints) VALUES (?, ?, ?, ?, ?, ?, ?, "
      "?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  for (std::size_t i = 0; i < axes.size(); ++i) {
    const AxisRecord& r = axes[i];
    const int axis = static_cast<int>(i);
    AxisRow row;
    row.trial = t.trial;
    row.axis = axis;
    row.kappa = r.report.kappa;
    row.p = r.report.p;
    row.r_delta = r.report.r_delta;
    row.norm_inf = r.report.norm_inf;
    row.norm_2 = r.report.norm_2;
    row.clipped = r.clipped;
    row.diverging = r.diverging;
    row.growth = r.growth;
    row.next_iteration = r.next.iteration;
    row.next_p = r.next.p;
    row.next_P_rows = r.next.P.rows();
    row.applied_from = r.applied_from;
    row.adjoint = r.report.adjoint_trial ? 1 : 0;
    row.next_waits = r.next.nominal_u.size() != 0 ? 1 : 0;
    auto count = [](const std::optional<long>& v) {
      return v ? std::optional<double>(static_cast<double>(*v)) : std::nullopt;
    };
    row.solver_iterations = count(r.report.solver_iterations);
    row.solver_residual = r.report.solver_residual;
    row.active_constraints = count(r.report.active_constraints);
    st.bind(1, row.trial).bind(2, row.axis);
    st.bind(3, row.kappa).bind(4, row.p).bind(5, row.r_delta);
    st.bind(6, row.norm_inf).bind(7, row.norm_2);
    st.bind(8, row.clipped).bind(9, row.diverging).bind(10, row.growth);
    st.bind(11, row.next_iteration).bind(12, row.next_p).bind(13, row.next_P_rows);
    st.bind(14, stored(row.checksum())).bind(15, row.applied_from);
    st.bind(16, row.adjoint).bind(17, row.next_waits);
    auto bind_count = [&](int i, const std::optional<long>& v) {
      if (v)
        st.bind(i, static_cast<std::int64_t>(*v));
      else
        st.bind_null(i);
    };
    bind_count(18, r.report.solver_iterations);
    st.bind(19, row.solver_residual);
    bind_count(20, r.report.active_constraints);
    st.run();
    if (!measured_written) {
      put_signal(t.trial, axis, "measured", r.measured);
    } else if (r.measured.size() != 0) {  // given back once written ahead
      assert(std::endian::native == std::endian::big ||
             Digest("signals")
                     .integer(t.trial)
                     .integer(axis)
                     .text("measured")
                     .with_bytes(r.measured.data(), static_cast<std::size_t>(r.measured.size()) *
                                                        8) == measured_sums_[i]);
    }
    if (!written_ahead(i)) put_axis_signals(t.trial, axis, r);
  }
  return t.trial;
}

int Store::abandon_after(long iteration) {
  auto all = verified_trials();
  Head head = read_head();
  auto st = db_.prepare("UPDATE trials SET abandoned = 1, checksum = ? WHERE trial = ?");
  int changed = 0;
  std::uint64_t digest = empty_digest;
  for (auto& t : all) {
    if (!t.abandoned && t.iteration > iteration) {
      t.abandoned = true;
      st.bind(1, stored(trial_checksum(t))).bind(2, t.trial).run();
      ++changed;
    }
    digest = chain(digest, trial_checksum(t));
  }
  head.digest = digest;
  write_head(head);
  return changed;
}

Store::PruneResult Store::prune(int keep) {
  if (keep < 1)
    throw InputError("--keep-signals " + std::to_string(keep) +
                     ": out of range, expected an integer >= 1 (the last trial's state is what "
                     "the next update learns from)");
  auto all = verified_trials();
  // The last `keep` active trials (by record, which is by iteration among active trials).
  std::vector<bool> kept(all.size(), false);
  int left = keep;
  for (std::size_t i = all.size(); i-- > 0 && left > 0;)
    if (!all[i].abandoned) {
      kept[i] = true;
      --left;
    }
  std::map<std::int64_t, bool> pruning;  // record -> its signals are removed now or were before
  for (std::size_t i = 0; i < all.size(); ++i) pruning[all[i].trial] = !kept[i];

  PruneResult result;
  // Kept trials whose applied input refers to a trial about to be pruned get their own copy.
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (!kept[i] || all[i].pruned) continue;
    auto st = db_.prepare(AxisRow::columns(version_) + "WHERE trial = ? ORDER BY axis");
    st.bind(1, all[i].trial);
    std::vector<AxisRow> rows;
    while (st.step()) {
      AxisRow row;
      if (!row.read(st) || row.axis < 0 || row.axis >= axes_)
        damaged(where(all[i], static_cast<int>(row.axis)) +
                ": its learning state fails its checksum");
      rows.push_back(row);
    }
    for (AxisRow& row : rows) {
      if (row.applied_from == 0 || !pruning.count(row.applied_from) ||
          !pruning.at(row.applied_from))
        continue;
      const int axis = static_cast<int>(row.axis);
      const Eigen::VectorXd applied = output_of(row.applied_from, axis, all[i]);
      put_signal(all[i].trial, axis, "applied", applied);
      row.applied_from = 0;
      db_.prepare(
             "UPDATE trial_axes SET applied_from = 0, checksum = ? WHERE trial = ? AND axis = ?")
          .bind(1, stored(row.checksum()))
          .bind(2, row.trial)
          .bind(3, row.axis)
          .run();
      ++result.materialised;
    }
  }
  Head head = read_head();
  std::uint64_t digest = empty_digest;
  auto del = db_.prepare("DELETE FROM signals WHERE trial = ?");
  auto mark = db_.prepare("UPDATE trials SET pruned = 1, checksum = ? WHERE trial = ?");
  for (std::size_t i = 0; i < all.size(); ++i) {
    TrialInfo& t = all[i];
    if (!kept[i] && !t.pruned) {
      del.bind(1, t.trial).run();
      t.pruned = true;
      mark.bind(1, stored(trial_checksum(t))).bind(2, t.trial).run();
      result.pruned.push_back(t);
    }
    if (kept[i] && !t.pruned) result.reachable.push_back(t);
    digest = chain(digest, trial_checksum(t));
  }
  head.digest = digest;
  write_head(head);
  add_event("prune", "kept the signals of " + std::to_string(result.reachable.size()) +
                         " trials, pruned " + std::to_string(result.pruned.size()));
  return result;
}

void Store::vacuum() { db_.exec("VACUUM"); }

void Store::add_event(const std::string& kind, const std::string& detail) {
  db_.prepare("INSERT INTO events(at, kind, detail) VALUES (?, ?, ?)")
      .bind(1, now_utc())
      .bind(2, kind)
      .bind(3, detail)
      .run();
}

std::vector<HistoryRow> Store::history() {
  const auto all = verified_trials();
  std::map<std::int64_t, std::size_t> index;
  for (std::size_t i = 0; i < all.size(); ++i) index[all[i].trial] = i;
  std::vector<int> count(all.size(), 0);
  std::vector<HistoryRow> out;
  auto st = db_.prepare(AxisRow::columns(version_) + "ORDER BY trial, axis");
  while (st.step()) {
    AxisRow row;
    const bool ok = row.read(st);
    const auto it = index.find(row.trial);
    if (it == index.end())
      damaged("trial record " + std::to_string(row.trial) + " has a state but no trial row");
    const TrialInfo& t = all[it->second];
    if (row.axis < 0 || row.axis >= axes_)
      damaged(where(t, -1) + ": axis row " + std::to_string(row.axis) + " is out of range");
    if (!ok) damaged(where(t, static_cast<int>(row.axis)) + ": its report fails its checksum");
    ++count[it->second];
    HistoryRow h;
    h.trial = t;
    h.axis = static_cast<int>(row.axis);
    h.axis_name = axis_names_[static_cast<std::size_t>(row.axis)];
    h.kappa = row.kappa;
    h.p = row.p;
    h.r_delta = row.r_delta;
    h.norm_inf = row.norm_inf;
    h.norm_2 = row.norm_2;
    h.clipped = row.clipped != 0;
    h.diverging = row.diverging != 0;
    h.kind = row.adjoint      ? TrialKind::adjoint
             : row.next_waits ? TrialKind::nominal
                              : TrialKind::ordinary;
    if (row.solver_iterations) h.solver_iterations = static_cast<long>(*row.solver_iterations);
    h.solver_residual = row.solver_residual;
    if (row.active_constraints) h.active_constraints = static_cast<long>(*row.active_constraints);
    out.push_back(std::move(h));
  }
  for (std::size_t i = 0; i < all.size(); ++i)
    if (count[i] != axes_)
      damaged(where(all[i], -1) + ": " + std::to_string(count[i]) + " axis rows, expected " +
              std::to_string(axes_));
  return out;
}

}  // namespace ilc::app
