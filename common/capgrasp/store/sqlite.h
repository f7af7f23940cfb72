// Thin RAII layer over SQLite: a connection and prepared statements. Every call is checked;
// failures throw Error(kDatabase) naming the file, the SQL and SQLite's message.
// A Database is used by one thread at a time (the builder's single writer; the server opens
// one read-only connection per worker thread).
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace capgrasp::store {

class Database;

class Statement {
 public:
  Statement(Database& db, std::string_view sql);
  Statement(Statement&&) noexcept = default;
  Statement& operator=(Statement&&) noexcept = default;

  // Binds by 1-based index. Returns *this for chaining.
  Statement& Bind(int index, std::int64_t value);
  Statement& Bind(int index, int value) { return Bind(index, static_cast<std::int64_t>(value)); }
  Statement& Bind(int index, double value);
  Statement& Bind(int index, std::string_view value);
  Statement& Bind(int index, const char* value) { return Bind(index, std::string_view(value)); }
  Statement& BindBlob(int index, std::span<const std::uint8_t> bytes);
  Statement& BindNull(int index);
  template <typename T>
  Statement& Bind(int index, const std::optional<T>& value) {
    return value ? Bind(index, *value) : BindNull(index);
  }

  // Steps once: true when a row is available, false when done.
  bool Step();
  // Steps to completion (statements without rows).
  void Run();
  void Reset();

  int ColumnCount() const { return sqlite3_column_count(stmt_.get()); }
  // SQLITE_INTEGER, SQLITE_FLOAT, SQLITE_TEXT, SQLITE_BLOB or SQLITE_NULL.
  int ColumnType(int col) const { return sqlite3_column_type(stmt_.get(), col); }
  bool IsNull(int col) const;
  std::int64_t Int(int col) const;
  double Double(int col) const;
  std::string Text(int col) const;
  std::vector<std::uint8_t> Blob(int col) const;
  std::optional<double> OptDouble(int col) const;
  std::optional<std::string> OptText(int col) const;

 private:
  void Check(int rc, const char* what) const;
  struct Finalizer {
    void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
  };
  sqlite3* db_;
  std::string sql_;
  std::unique_ptr<sqlite3_stmt, Finalizer> stmt_;
};

class Database {
 public:
  enum class Mode { kReadOnly, kReadWrite, kCreate };
  // Opens (or creates) the file; foreign keys on, a busy timeout so readers and the writer
  // can share a WAL file.
  Database(const std::filesystem::path& path, Mode mode);
  // An in-memory database (tests).
  static Database InMemory();

  Database(Database&&) noexcept = default;
  Database& operator=(Database&&) noexcept = default;

  void Exec(std::string_view sql);
  Statement Prepare(std::string_view sql) { return Statement(*this, sql); }
  std::int64_t LastInsertId() const;
  int UserVersion();
  const std::filesystem::path& path() const { return path_; }
  sqlite3* handle() const { return db_.get(); }
  [[noreturn]] void Fail(const std::string& what, int rc) const;

 private:
  Database() = default;
  struct Closer {
    void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
  };
  std::filesystem::path path_;
  std::unique_ptr<sqlite3, Closer> db_;
};

// A scoped transaction: BEGIN IMMEDIATE on construction, ROLLBACK unless Commit() was called.
class Transaction {
 public:
  explicit Transaction(Database& db);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void Commit();

 private:
  Database& db_;
  bool done_ = false;
};

}  // namespace capgrasp::store
