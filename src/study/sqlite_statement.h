// Thin RAII wrappers over libsqlite3 for the study area (private to src/study): a prepared statement with
// typed binds and columns, and a transaction that rolls back unless committed.
#pragma once

#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"

namespace leaf_probe::study::detail {

inline Error sqliteError(sqlite3* db, const std::string& what) { return Error{what + ": " + sqlite3_errmsg(db)}; }

/// Runs SQL without parameters or results (PRAGMAs, DDL, BEGIN/COMMIT).
inline Status exec(sqlite3* db, const std::string& sql) {
  char* message = nullptr;
  if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
    // The statement's first words name it in the message ("PRAGMA journal_mode = WAL: ...").
    const size_t start = std::min(sql.find_first_not_of(" \n"), sql.size());
    const std::string label = sql.substr(start, sql.find_first_of("\n(", start) - start);
    Error error{label + ": " + (message ? message : sqlite3_errmsg(db))};
    sqlite3_free(message);
    return error;
  }
  return Status::Ok();
}

class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) error_ = sqlite3_errmsg(db);
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Binds are 1-based, as in SQLite. A non-finite double is stored as NULL ("not known").
  Statement& bind(int index, int64_t value) { return check(sqlite3_bind_int64(stmt_, index, value)); }
  Statement& bind(int index, int value) { return bind(index, static_cast<int64_t>(value)); }
  Statement& bind(int index, double value) {
    return check(std::isfinite(value) ? sqlite3_bind_double(stmt_, index, value) : sqlite3_bind_null(stmt_, index));
  }
  Statement& bind(int index, const std::string& value) {
    return check(sqlite3_bind_text(stmt_, index, value.data(), static_cast<int>(value.size()), SQLITE_TRANSIENT));
  }
  Statement& bind(int index, const char* value) { return bind(index, std::string(value)); }
  /// An empty string binds NULL.
  Statement& bindTextOrNull(int index, const std::string& value) {
    return value.empty() ? check(sqlite3_bind_null(stmt_, index)) : bind(index, value);
  }
  template <typename T>
  Statement& bind(int index, const std::optional<T>& value) {
    return value ? bind(index, *value) : check(sqlite3_bind_null(stmt_, index));
  }
  Statement& bindBlob(int index, const std::vector<unsigned char>& bytes) {
    // A zero-length blob needs zeroblob: a null pointer would bind NULL.
    // blob64: a scan of many points must not wrap an int; SQLite refuses one past its length limit ("too big").
    return check(bytes.empty() ? sqlite3_bind_zeroblob(stmt_, index, 0)
                               : sqlite3_bind_blob64(stmt_, index, bytes.data(), bytes.size(), SQLITE_TRANSIENT));
  }

  /// Next row: true for a row, false when done or on error (then error() is set).
  bool next() {
    if (!error_.empty()) return false;
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) error_ = sqlite3_errmsg(db_);
    return false;
  }
  /// Runs a statement that returns no rows.
  Status run(const std::string& what) {
    while (next()) {
    }
    return status(what);
  }
  Status status(const std::string& what) const {
    if (error_.empty()) return Status::Ok();
    return Error{what + ": " + error_};
  }
  bool failed() const { return !error_.empty(); }

  // Columns are 0-based, as in SQLite.
  bool isNull(int column) const { return sqlite3_column_type(stmt_, column) == SQLITE_NULL; }
  int64_t int64(int column) const { return sqlite3_column_int64(stmt_, column); }
  /// NULL reads as NaN.
  double real(int column) const { return isNull(column) ? std::nan("") : sqlite3_column_double(stmt_, column); }
  std::optional<double> optionalReal(int column) const {
    return isNull(column) ? std::nullopt : std::optional<double>(sqlite3_column_double(stmt_, column));
  }
  std::optional<int64_t> optionalInt64(int column) const {
    return isNull(column) ? std::nullopt : std::optional<int64_t>(sqlite3_column_int64(stmt_, column));
  }
  /// NULL reads as "".
  std::string text(int column) const {
    const auto* p = sqlite3_column_text(stmt_, column);
    return p ? std::string(reinterpret_cast<const char*>(p), static_cast<size_t>(sqlite3_column_bytes(stmt_, column)))
             : std::string();
  }
  std::vector<unsigned char> blob(int column) const {
    const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(stmt_, column));
    const int n = sqlite3_column_bytes(stmt_, column);
    return p ? std::vector<unsigned char>(p, p + n) : std::vector<unsigned char>();
  }
  int columnCount() const { return sqlite3_column_count(stmt_); }
  const char* columnName(int column) const { return sqlite3_column_name(stmt_, column); }
  int columnType(int column) const { return sqlite3_column_type(stmt_, column); }

 private:
  Statement& check(int rc) {
    if (rc != SQLITE_OK && error_.empty()) error_ = sqlite3_errmsg(db_);
    return *this;
  }

  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string error_;
};

/// BEGIN IMMEDIATE (a write transaction: the write lock is taken at once, so a busy database fails here, not
/// half-way) or BEGIN DEFERRED (a read snapshot); rolled back on destruction unless committed.
class Transaction {
 public:
  enum class Kind { kRead, kWrite };
  explicit Transaction(sqlite3* db) : db_(db) {}
  ~Transaction() {
    if (active_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  Status begin(Kind kind) {
    Status s = exec(db_, kind == Kind::kWrite ? "BEGIN IMMEDIATE" : "BEGIN DEFERRED");
    active_ = s.ok();
    return s;
  }
  Status commit() {
    Status s = exec(db_, "COMMIT");
    if (s.ok()) active_ = false;
    return s;
  }

 private:
  sqlite3* db_;
  bool active_ = false;
};

}  // namespace leaf_probe::study::detail
