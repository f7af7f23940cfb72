#include "capgrasp/store/fit_priors_store.h"

#include <cmath>
#include <string>

#include "capgrasp/store/neighbours_store.h"
#include "capgrasp/util/error.h"

namespace capgrasp::store {

void InsertFitPriors(Database& db,
                     std::int64_t scan_model_id,
                     const std::vector<FitPriorRecord>& rows,
                     double seconds) {
  Transaction tx(db);
  db.Prepare("DELETE FROM fit_priors WHERE scan_model_id = ?1").Bind(1, scan_model_id).Run();
  auto st = db.Prepare(
      "INSERT INTO fit_priors (scan_model_id, omega, model_id, scans, score_sum, score_sum2) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
  for (const FitPriorRecord& r : rows) {
    const std::string what = "InsertFitPriors: scan model " + std::to_string(scan_model_id) +
                             ", model " + std::to_string(r.model_id) + " at " +
                             std::string(SolidAngleName(r.omega));
    if (r.scan_model_id != scan_model_id)
      ThrowInvalid(what + ": a row of scan model " + std::to_string(r.scan_model_id));
    if (r.model_id == scan_model_id) ThrowInvalid(what + ": a model scored on its own scans");
    if (r.scans < 1) ThrowInvalid(what + ": scans = " + std::to_string(r.scans));
    if (!std::isfinite(r.score_sum) || !std::isfinite(r.score_sum2) || r.score_sum2 < 0)
      ThrowInvalid(what + ": the score sums are not finite");
    st.Bind(1, scan_model_id)
        .Bind(2, std::string(SolidAngleName(r.omega)))
        .Bind(3, r.model_id)
        .Bind(4, r.scans)
        .Bind(5, r.score_sum)
        .Bind(6, r.score_sum2)
        .Run();
  }
  MarkStage(db, scan_model_id, kPriorsStage, seconds);
  tx.Commit();
}

std::vector<FitPriorRecord> LoadFitPriors(Database& db) {
  std::vector<FitPriorRecord> out;
  {
    auto has =
        db.Prepare("SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'fit_priors'");
    if (!has.Step()) return out;
  }
  auto st = db.Prepare(
      "SELECT scan_model_id, omega, model_id, scans, score_sum, score_sum2 FROM fit_priors "
      "ORDER BY 1, 2, 3");
  while (st.Step()) {
    FitPriorRecord r;
    r.scan_model_id = st.Int(0);
    try {
      r.omega = ParseSolidAngle(st.Text(1));
    } catch (const Error&) {
      ThrowDatabase("fit_priors row of scan model " + std::to_string(r.scan_model_id) +
                    ": omega '" + st.Text(1) + "' is not a standard solid angle");
    }
    r.model_id = st.Int(2);
    r.scans = static_cast<int>(st.Int(3));
    r.score_sum = st.Double(4);
    r.score_sum2 = st.Double(5);
    out.push_back(r);
  }
  return out;
}

}  // namespace capgrasp::store
