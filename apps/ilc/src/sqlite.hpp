// A thin RAII layer over the SQLite C API.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace ilc::app {

class Statement;

class Database {
 public:
  enum class Mode {
    read_write,  ///< an existing file, read and written
    read_only,   ///< an existing file, never written (SQLITE_OPEN_READONLY)
    create,      ///< a new file
  };
  /// Opens the file in the given mode. Throws Failure.
  Database(const std::filesystem::path& path, Mode mode);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  void exec(const std::string& sql);
  Statement prepare(const std::string& sql);
  std::int64_t last_insert_rowid() const;
  sqlite3* handle() const { return db_; }
  const std::string& path() const { return path_; }
  /// Throws Failure "<path>: <what> (SQLite: <message>)"; when SQLite reports a malformed
  /// file (SQLITE_CORRUPT, SQLITE_NOTADB) the message says that the store is damaged.
  [[noreturn]] void fail(const std::string& what) const;

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

class Statement {
 public:
  Statement(Database& db, const std::string& sql);
  ~Statement();
  Statement(Statement&& other) noexcept;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int i, std::int64_t v);
  Statement& bind(int i, double v);
  Statement& bind(int i, std::optional<double> v);
  Statement& bind(int i, std::string_view v);
  /// The blob must stay alive until the statement is stepped (SQLITE_STATIC).
  Statement& bind_blob(int i, const void* data, std::size_t bytes);
  Statement& bind_null(int i);
  /// True when a row is available; false when done.
  bool step();
  /// step() expecting no row.
  void run();
  void reset();

  std::int64_t integer(int col) const;
  double real(int col) const;
  std::optional<double> optional_real(int col) const;
  bool is_null(int col) const;
  std::string text(int col) const;
  const void* blob(int col) const;
  std::size_t blob_bytes(int col) const;

 private:
  Database* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

}  // namespace ilc::app
