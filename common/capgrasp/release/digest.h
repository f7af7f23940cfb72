// A release's content as digests: per table of the file, its row count and the SHA-256 of its
// rows ordered by every column, with the columns that record clocks, timings and the machine
// left out (names ending in _at or seconds, stage_timings_json, cores, jobs); and one SHA-256
// over every table. Two builds of the same inputs and parameters have the same digest whatever
// the jobs, the shards of a work-directory build (cluster.h), the kills and resumes. Values are
// hashed by type and exact bytes (a REAL by its 8 bytes, not its printed text).
// Opens its own read-only connection; thread-compatible.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace capgrasp::release {

struct TableDigest {
  std::string table;
  std::int64_t rows = 0;
  std::string sha256;
  std::vector<std::string> columns;  // the columns hashed
};

struct ReleaseDigest {
  std::vector<TableDigest> tables;  // by name
  std::string sha256;               // over every table's name, row count and digest
  // "TABLE ROWS SHA256" per line, then "release SHA256".
  std::string Text() const;
};

// Throws Error(kIo / kDatabase) for a missing file or one SQLite cannot read.
ReleaseDigest DigestRelease(const std::filesystem::path& path);

// Whether a column is a clock, timing or machine column (left out of the digest).
bool IsTimingColumn(const std::string& column);

}  // namespace capgrasp::release
