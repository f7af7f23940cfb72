#include "capgrasp/store/neighbours_store.h"

#include <cmath>
#include <set>
#include <string>

#include "capgrasp/store/blob.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/strings.h"

namespace capgrasp::store {

std::vector<std::uint8_t> PoseBlob(const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.linear());
  const double v[7] = {pose.translation().x(),
                       pose.translation().y(),
                       pose.translation().z(),
                       q.w(),
                       q.x(),
                       q.y(),
                       q.z()};
  return ToBlob(v, 7);
}

Eigen::Isometry3d PoseFromBlob(const std::vector<std::uint8_t>& bytes, const std::string& what) {
  double v[7];
  FromBlob(bytes, 7, v, what);
  const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
  if (!(std::abs(q.norm() - 1.0) < 1e-6)) ThrowDatabase(what + ": quaternion not unit");
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = q.normalized().toRotationMatrix();
  pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return pose;
}

void MarkStage(Database& db, std::int64_t model_id, const char* stage, double seconds) {
  db.Prepare(
        "INSERT OR REPLACE INTO model_stages (model_id, stage, finished_at, seconds) VALUES "
        "(?1, ?2, ?3, ?4)")
      .Bind(1, model_id)
      .Bind(2, stage)
      .Bind(3, UtcNowIso8601())
      .Bind(4, seconds)
      .Run();
}

void InsertNeighbours(Database& db,
                      std::int64_t model_id,
                      const std::vector<NeighbourRecord>& neighbours,
                      double seconds) {
  Transaction tx(db);
  db.Prepare("DELETE FROM neighbours WHERE model_id = ?1").Bind(1, model_id).Run();
  auto st = db.Prepare(
      "INSERT INTO neighbours (model_id, rank, neighbour_id, distance, transform, residual_m, "
      "inlier_fraction) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)");
  for (std::size_t k = 0; k < neighbours.size(); ++k) {
    const NeighbourRecord& n = neighbours[k];
    const std::string what =
        "InsertNeighbours: model " + std::to_string(model_id) + " rank " + std::to_string(n.rank);
    if (n.model_id != model_id)
      ThrowInvalid(what + ": a row of model " + std::to_string(n.model_id));
    if (n.neighbour_id == model_id) ThrowInvalid(what + ": the model is its own neighbour");
    if (n.rank != static_cast<int>(k)) ThrowInvalid(what + ": ranks must be 0..n-1 in order");
    st.Bind(1, model_id)
        .Bind(2, n.rank)
        .Bind(3, n.neighbour_id)
        .Bind(4, n.distance)
        .BindBlob(5, PoseBlob(n.transform))
        .Bind(6, n.residual_m)
        .Bind(7, n.inlier_fraction)
        .Run();
  }
  MarkStage(db, model_id, kNeighboursStage, seconds);
  tx.Commit();
}

std::vector<NeighbourRecord> LoadNeighbours(Database& db, std::int64_t model_id) {
  std::vector<NeighbourRecord> out;
  auto st = db.Prepare(
      "SELECT rank, neighbour_id, distance, transform, residual_m, inlier_fraction FROM "
      "neighbours WHERE model_id = ?1 ORDER BY rank");
  st.Bind(1, model_id);
  while (st.Step()) {
    NeighbourRecord n;
    n.model_id = model_id;
    n.rank = static_cast<int>(st.Int(0));
    n.neighbour_id = st.Int(1);
    n.distance = st.Double(2);
    n.transform = PoseFromBlob(st.Blob(3),
                               "neighbours of model " + std::to_string(model_id) + " rank " +
                                   std::to_string(n.rank) + " (transform)");
    n.residual_m = st.Double(4);
    n.inlier_fraction = st.Double(5);
    out.push_back(n);
  }
  return out;
}

void InsertCrossTests(Database& db,
                      std::int64_t model_id,
                      const std::vector<CrossTestRecord>& tests,
                      double seconds) {
  std::set<std::int64_t> instances;
  {
    auto st = db.Prepare("SELECT instance_id FROM model_instances WHERE model_id = ?1");
    st.Bind(1, model_id);
    while (st.Step()) instances.insert(st.Int(0));
  }
  Transaction tx(db);
  db.Prepare(
        "DELETE FROM crosstests WHERE instance_id IN (SELECT instance_id FROM model_instances "
        "WHERE model_id = ?1)")
      .Bind(1, model_id)
      .Run();
  auto st = db.Prepare(
      "INSERT INTO crosstests (instance_id, rank, target_instance_id, neighbour_rank, state, "
      "epsilon, num_contacts, approach_m, direct_state, direct_epsilon) VALUES (?1, ?2, ?3, ?4, "
      "?5, ?6, ?7, ?8, ?9, ?10)");
  for (const CrossTestRecord& c : tests) {
    if (!instances.count(c.instance_id))
      ThrowInvalid("InsertCrossTests: model " + std::to_string(model_id) + ": instance " +
                   std::to_string(c.instance_id) + " is not one of its instances");
    st.Bind(1, c.instance_id)
        .Bind(2, c.rank)
        .Bind(3, c.target_instance_id)
        .Bind(4, c.neighbour_rank)
        .Bind(5, c.state)
        .Bind(6, c.epsilon)
        .Bind(7, c.num_contacts)
        .Bind(8, c.approach_m)
        .Bind(9, c.direct_state)
        .Bind(10, c.direct_epsilon)
        .Run();
  }
  MarkStage(db, model_id, kCrossTestsStage, seconds);
  tx.Commit();
}

std::vector<CrossTestRecord> LoadCrossTests(Database& db, std::int64_t model_id) {
  std::vector<CrossTestRecord> out;
  auto st = db.Prepare(
      "SELECT instance_id, rank, target_instance_id, neighbour_rank, state, epsilon, "
      "num_contacts, approach_m, direct_state, direct_epsilon FROM crosstests WHERE instance_id "
      "IN (SELECT instance_id FROM model_instances WHERE model_id = ?1) ORDER BY 1, 2, 3");
  st.Bind(1, model_id);
  while (st.Step()) {
    CrossTestRecord c;
    c.instance_id = st.Int(0);
    c.rank = static_cast<int>(st.Int(1));
    c.target_instance_id = st.Int(2);
    c.neighbour_rank = static_cast<int>(st.Int(3));
    c.state = static_cast<int>(st.Int(4));
    c.epsilon = st.Double(5);
    c.num_contacts = static_cast<int>(st.Int(6));
    c.approach_m = st.Double(7);
    c.direct_state = static_cast<int>(st.Int(8));
    c.direct_epsilon = st.Double(9);
    out.push_back(c);
  }
  return out;
}

std::vector<GraspTransfer> LoadGraspTransfers(Database& db) {
  std::vector<GraspTransfer> out;
  {
    auto has =
        db.Prepare("SELECT 1 FROM sqlite_master WHERE type = 'view' AND name = 'grasp_transfer'");
    if (!has.Step()) return out;
  }
  auto st = db.Prepare(
      "SELECT instance_id, rank, tested, closed_on, mean_epsilon FROM grasp_transfer ORDER BY 1, "
      "2");
  while (st.Step()) {
    GraspTransfer t;
    t.instance_id = st.Int(0);
    t.rank = static_cast<int>(st.Int(1));
    t.tested = static_cast<int>(st.Int(2));
    t.closed_on = static_cast<int>(st.Int(3));
    t.mean_epsilon = st.Double(4);
    out.push_back(t);
  }
  return out;
}

}  // namespace capgrasp::store
