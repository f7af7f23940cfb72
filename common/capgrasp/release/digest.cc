#include "capgrasp/release/digest.h"

#include <cstring>

#include "capgrasp/store/sqlite.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/sha256.h"

namespace capgrasp::release {
namespace {

bool EndsWith(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

// One value: a type tag, its length and its bytes, so no two rows hash alike by accident.
void HashValue(Sha256& h, const store::Statement& st, int c) {
  const int type = st.ColumnType(c);
  const char tag = static_cast<char>('0' + type);
  h.Update(&tag, 1);
  std::string bytes;
  if (type == SQLITE_INTEGER) {
    bytes = std::to_string(st.Int(c));
  } else if (type == SQLITE_FLOAT) {
    const double v = st.Double(c);
    bytes.assign(reinterpret_cast<const char*>(&v), sizeof v);
  } else if (type == SQLITE_TEXT || type == SQLITE_BLOB) {
    const auto b = st.Blob(c);
    bytes.assign(reinterpret_cast<const char*>(b.data()), b.size());
  }
  const std::uint64_t n = bytes.size();
  h.Update(&n, sizeof n);
  h.Update(bytes);
}

}  // namespace

bool IsTimingColumn(const std::string& column) {
  return EndsWith(column, "_at") || EndsWith(column, "seconds") || column == "stage_timings_json" ||
         column == "cores" || column == "jobs";
}

ReleaseDigest DigestRelease(const std::filesystem::path& path) {
  if (!std::filesystem::is_regular_file(path)) ThrowIo(path.string() + ": no such release file");
  store::Database db(path, store::Database::Mode::kReadOnly);
  ReleaseDigest d;
  std::vector<std::string> tables;
  for (auto st = db.Prepare(
           "SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite_%' "
           "ORDER BY name");
       st.Step();)
    tables.push_back(st.Text(0));
  Sha256 all;
  for (const auto& table : tables) {
    TableDigest t;
    t.table = table;
    for (auto st = db.Prepare("PRAGMA table_info(\"" + table + "\")"); st.Step();)
      if (!IsTimingColumn(st.Text(1))) t.columns.push_back(st.Text(1));
    std::string cols, order;
    for (std::size_t i = 0; i < t.columns.size(); ++i) {
      cols += (i ? ", " : "") + ("\"" + t.columns[i] + "\"");
      order += (i ? ", " : "") + std::to_string(i + 1);
    }
    Sha256 h;
    if (!t.columns.empty()) {
      auto st = db.Prepare("SELECT " + cols + " FROM \"" + table + "\" ORDER BY " + order);
      while (st.Step()) {
        for (int c = 0; c < st.ColumnCount(); ++c) HashValue(h, st, c);
        ++t.rows;
      }
    }
    t.sha256 = h.HexDigest();
    all.Update(table + " " + std::to_string(t.rows) + " " + t.sha256 + "\n");
    d.tables.push_back(std::move(t));
  }
  d.sha256 = all.HexDigest();
  return d;
}

std::string ReleaseDigest::Text() const {
  std::string s;
  for (const auto& t : tables) s += t.table + " " + std::to_string(t.rows) + " " + t.sha256 + "\n";
  return s + "release " + sha256 + "\n";
}

}  // namespace capgrasp::release
