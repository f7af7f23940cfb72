#include "capgrasp/store/sqlite.h"

#include "capgrasp/util/error.h"

namespace capgrasp::store {

Database::Database(const std::filesystem::path& path, Mode mode) : path_(path) {
  // URI names allow ATTACH 'file:...?immutable=1' (a work-directory build reads finished shard
  // files on a shared filesystem without taking locks there).
  int flags = SQLITE_OPEN_NOMUTEX | SQLITE_OPEN_URI;
  switch (mode) {
    case Mode::kReadOnly:
      flags |= SQLITE_OPEN_READONLY;
      break;
    case Mode::kReadWrite:
      flags |= SQLITE_OPEN_READWRITE;
      break;
    case Mode::kCreate:
      flags |= SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE;
      break;
  }
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, flags, nullptr);
  db_.reset(raw);
  if (rc != SQLITE_OK) Fail("cannot open", rc);
  sqlite3_extended_result_codes(raw, 1);
  // Readers and the single writer share the file: wait rather than fail on a lock.
  sqlite3_busy_timeout(raw, 10000);
  // Foreign keys are off by default in SQLite; the schema relies on them.
  Exec("PRAGMA foreign_keys = ON");
}

Database Database::InMemory() {
  Database db;
  db.path_ = ":memory:";
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open(":memory:", &raw);
  db.db_.reset(raw);
  if (rc != SQLITE_OK) db.Fail("cannot open", rc);
  db.Exec("PRAGMA foreign_keys = ON");
  return db;
}

void Database::Fail(const std::string& what, int rc) const {
  std::string msg = path_.string() + ": " + what + ": ";
  msg += db_ ? sqlite3_errmsg(db_.get()) : sqlite3_errstr(rc);
  ThrowDatabase(msg);
}

void Database::Exec(std::string_view sql) {
  char* err = nullptr;
  const std::string s(sql);
  const int rc = sqlite3_exec(db_.get(), s.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg =
        path_.string() + ": " + (err ? err : sqlite3_errstr(rc)) + " in: " + s.substr(0, 200);
    sqlite3_free(err);
    ThrowDatabase(msg);
  }
}

std::int64_t Database::LastInsertId() const { return sqlite3_last_insert_rowid(db_.get()); }

int Database::UserVersion() {
  auto st = Prepare("PRAGMA user_version");
  st.Step();
  return static_cast<int>(st.Int(0));
}

Statement::Statement(Database& db, std::string_view sql) : db_(db.handle()), sql_(sql) {
  sqlite3_stmt* raw = nullptr;
  const int rc =
      sqlite3_prepare_v2(db_, sql_.c_str(), static_cast<int>(sql_.size()), &raw, nullptr);
  stmt_.reset(raw);
  Check(rc, "prepare");
}

void Statement::Check(int rc, const char* what) const {
  if (rc == SQLITE_OK || rc == SQLITE_ROW || rc == SQLITE_DONE) return;
  const char* file = sqlite3_db_filename(db_, "main");
  ThrowDatabase(std::string(file && *file ? file : ":memory:") + ": " + what +
                " failed: " + sqlite3_errmsg(db_) + " in: " + sql_.substr(0, 200));
}

Statement& Statement::Bind(int index, std::int64_t value) {
  Check(sqlite3_bind_int64(stmt_.get(), index, value), "bind");
  return *this;
}
Statement& Statement::Bind(int index, double value) {
  Check(sqlite3_bind_double(stmt_.get(), index, value), "bind");
  return *this;
}
Statement& Statement::Bind(int index, std::string_view value) {
  Check(sqlite3_bind_text(
            stmt_.get(), index, value.data(), static_cast<int>(value.size()), SQLITE_TRANSIENT),
        "bind");
  return *this;
}
Statement& Statement::BindBlob(int index, std::span<const std::uint8_t> bytes) {
  Check(sqlite3_bind_blob(
            stmt_.get(), index, bytes.data(), static_cast<int>(bytes.size()), SQLITE_TRANSIENT),
        "bind");
  return *this;
}
Statement& Statement::BindNull(int index) {
  Check(sqlite3_bind_null(stmt_.get(), index), "bind");
  return *this;
}

bool Statement::Step() {
  const int rc = sqlite3_step(stmt_.get());
  Check(rc, "step");
  return rc == SQLITE_ROW;
}

void Statement::Run() {
  while (Step()) {
  }
  Reset();
}

void Statement::Reset() {
  sqlite3_reset(stmt_.get());
  sqlite3_clear_bindings(stmt_.get());
}

bool Statement::IsNull(int col) const {
  return sqlite3_column_type(stmt_.get(), col) == SQLITE_NULL;
}
std::int64_t Statement::Int(int col) const { return sqlite3_column_int64(stmt_.get(), col); }
double Statement::Double(int col) const { return sqlite3_column_double(stmt_.get(), col); }
std::string Statement::Text(int col) const {
  const auto* p = sqlite3_column_text(stmt_.get(), col);
  return p ? std::string(reinterpret_cast<const char*>(p),
                         static_cast<std::size_t>(sqlite3_column_bytes(stmt_.get(), col)))
           : std::string();
}
std::vector<std::uint8_t> Statement::Blob(int col) const {
  const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(stmt_.get(), col));
  const int n = sqlite3_column_bytes(stmt_.get(), col);
  return p ? std::vector<std::uint8_t>(p, p + n) : std::vector<std::uint8_t>();
}
std::optional<double> Statement::OptDouble(int col) const {
  if (IsNull(col)) return std::nullopt;
  return Double(col);
}
std::optional<std::string> Statement::OptText(int col) const {
  if (IsNull(col)) return std::nullopt;
  return Text(col);
}

Transaction::Transaction(Database& db) : db_(db) { db_.Exec("BEGIN IMMEDIATE"); }
Transaction::~Transaction() {
  if (!done_) {
    try {
      db_.Exec("ROLLBACK");
    } catch (...) {
      // Destructors must not throw; the connection reports the failure on its next use.
    }
  }
}
void Transaction::Commit() {
  db_.Exec("COMMIT");
  done_ = true;
}

}  // namespace capgrasp::store
