// Typed reads and writes of the hub correction's fit priors (schema/006_fit_priors.sql, the
// "priors" stage): per scanned model, solid angle and candidate model, the sums of the verified
// scores the candidate got from that model's simulated scans. One scanned model's rows are
// written in one transaction with its stage mark; a rerun for the same model replaces them.
// Free functions over a Database used by one thread at a time (see sqlite.h).
#pragma once

#include <cstdint>
#include <vector>

#include "capgrasp/store/sqlite.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp::store {

inline constexpr const char* kPriorsStage = "priors";

struct FitPriorRecord {
  std::int64_t scan_model_id = 0;      // the model whose scans were verified
  SolidAngle omega = SolidAngle::kPi;  // the scans' estimated solid angle
  std::int64_t model_id = 0;           // the candidate scored
  int scans = 0;                       // scores summed (> 0)
  double score_sum = 0, score_sum2 = 0;
  bool operator==(const FitPriorRecord&) const = default;
};

// Replaces the rows of `scan_model_id` and marks its "priors" stage. Throws
// Error(kInvalidInput) for a row of another scanned model, a candidate equal to it, a count
// below 1 or a non-finite sum.
void InsertFitPriors(Database& db,
                     std::int64_t scan_model_id,
                     const std::vector<FitPriorRecord>& rows,
                     double seconds);
// Every row, by (scan model, omega, model); empty for a release before schema 006 or before
// its priors stage ran. Throws Error(kDatabase) naming the row for an unknown solid angle.
std::vector<FitPriorRecord> LoadFitPriors(Database& db);

}  // namespace capgrasp::store
