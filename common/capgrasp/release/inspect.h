// Looking at a release file without changing it: `capgrasp-build status` (per stage, models done
// / rejected / left, and whether the release is complete) and `capgrasp-build verify` (SQLite's
// integrity and foreign-key checks, the schema version, and every model's stage marks against
// its rows: 60 views and feature rows, 60 bags of the codebook's width, grasps per instance within
// the release's limit, the release's neighbour count, one cross-test per grasp and tested
// neighbour, and blobs of the sizes their count columns give).
// Each opens its own read-only connection; safe to run beside a build (WAL readers).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace capgrasp::release {

struct StageStatus {
  std::string stage;
  std::size_t done = 0, rejected = 0, left = 0;
};

struct ReleaseStatus {
  std::size_t models = 0;
  std::vector<StageStatus> stages;  // pipeline order
  bool has_codebook = false;
  bool complete = false;  // every stage has nothing left and the codebook is there
  std::string release_id;
  std::string Text() const;
};

// Throws Error(kIo / kDatabase) for a missing file or one that is not a release.
ReleaseStatus ReadStatus(const std::filesystem::path& path);

// Every problem found, one sentence each naming the table, model, row or blob at fault; empty
// when the release is consistent. Throws only when the file cannot be opened at all.
std::vector<std::string> VerifyRelease(const std::filesystem::path& path);

}  // namespace capgrasp::release
