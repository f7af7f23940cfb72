// Alignment (issue 5): k-d tree (nearest, nearest facing) and closest points against brute
// force, the rough stage + ICP recovering a known rigid transform of a real mesh (the YCB mug,
// else a generated asymmetric mesh), ICP on a partial noisy sensor view, symmetry restarts
// recovering a half-turned start, repeated start hypotheses dropped, the robust selection cost,
// the k-d tree's seed grid, trimmed ICP with outliers, a thin closed wall paired with its near
// face, ADD-S on known answers, the scan size estimate, ICP from a neighbouring scale's pose,
// the selection and fine stage from a given start.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <numbers>
#include <random>

#include "capgrasp/align/aligner.h"
#include "capgrasp/align/measures.h"
#include "capgrasp/geometry/load.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/util/error.h"
#include "capgrasp/views/sensor.h"
#include "capgrasp/views/viewpoints.h"
#include "test_support.h"

namespace capgrasp::align {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

// An asymmetric solid: a box with a smaller box stuck on one side, off-centre (an "L" + knob).
Mesh AsymmetricMesh() {
  Mesh m = MakeBox({0.12, 0.08, 0.05});
  Mesh arm = MakeBox({0.04, 0.04, 0.09});
  arm.Transform(Eigen::Affine3d(Eigen::Translation3d(0.04, 0.02, 0.06)));
  Mesh knob = MakeBox({0.03, 0.05, 0.02});
  knob.Transform(Eigen::Affine3d(Eigen::Translation3d(-0.07, -0.01, 0.0)));
  m.Append(arm);
  m.Append(knob);
  return m;
}

// The YCB mug when the shared data is there, else the generated mesh.
Mesh TestMesh(std::string* name) {
  const auto path = testing::SharedData() / "ycb/025_mug/model.obj";
  if (!testing::SharedData().empty() && std::filesystem::exists(path)) {
    *name = "ycb mug";
    return LoadMesh(path);
  }
  *name = "generated";
  return AsymmetricMesh();
}

Eigen::Isometry3d Pose(double angle_deg, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = Eigen::AngleAxisd(angle_deg * kDeg, axis.normalized()).toRotationMatrix();
  p.translation() = t;
  return p;
}

// Bags that identify each view of the lattice (bit v for view v): two models whose lattices
// are the same up to a rotation then match view for view, as the real codebook would.
std::vector<Bag> IndexBags() {
  std::vector<Bag> bags;
  for (int v = 0; v < kNumViews; ++v) {
    Bag b(64);
    b.Set(v);
    bags.push_back(b);
  }
  return bags;
}

TEST(PointIndex, NearestMatchesBruteForce) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector3d> pts(5000);
  for (auto& p : pts) p = {u(rng), u(rng), u(rng)};
  const PointIndex index(pts);
  for (int q = 0; q < 300; ++q) {
    const Eigen::Vector3d x(u(rng) * 1.3, u(rng) * 1.3, u(rng) * 1.3);
    double best = 1e9;
    for (const auto& p : pts) best = std::min(best, (p - x).squaredNorm());
    double d2 = 0;
    const int i = index.Nearest(x, &d2);
    ASSERT_GE(i, 0);
    EXPECT_NEAR(d2, best, 1e-6);
    EXPECT_NEAR((pts[i] - x).squaredNorm(), best, 1e-6);
  }
  EXPECT_EQ(index.Nearest({5, 5, 5}, nullptr, 0.01), -1);  // nothing within the radius
  // A hint (any point, near or far) only sets the bound to beat: the nearest is the same.
  for (int q = 0; q < 300; ++q) {
    const Eigen::Vector3d x(u(rng) * 1.3, u(rng) * 1.3, u(rng) * 1.3);
    double best = 1e9;
    int truth = -1;
    for (std::size_t j = 0; j < pts.size(); ++j)
      if (const double d = (pts[j] - x).squaredNorm(); d < best)
        best = d, truth = static_cast<int>(j);
    for (const int hint : {truth, static_cast<int>(rng() % pts.size()), -1}) {
      double d2 = 0;
      const int i = index.Nearest(x, &d2, std::numeric_limits<double>::infinity(), hint);
      ASSERT_GE(i, 0);
      EXPECT_NEAR(d2, best, 1e-6) << "hint " << hint;
    }
  }
}

TEST(PointIndex, SeedGridKeepsNearestExactAndSeedsNearTheCell) {
  // Points on a sphere shell (a surface, as the model samples are), queries in and around it.
  std::mt19937_64 rng(4);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u(-1.6, 1.6);
  std::vector<Eigen::Vector3d> pts(4000);
  for (auto& p : pts) p = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  const int cells = 20;
  const double margin = 0.25;
  const PointIndex index(pts, cells, margin);
  ASSERT_TRUE(index.has_seed_grid());
  const double cell = (2 + 2 * margin) / cells;  // the box is about 2 + 2 margin on a side
  int far_off = 0;
  for (int q = 0; q < 400; ++q) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    double best = 1e9;
    for (const auto& p : pts) best = std::min(best, (p - x).squaredNorm());
    double d2 = 0;
    ASSERT_GE(index.Nearest(x, &d2), 0);
    EXPECT_NEAR(d2, best, 1e-6);  // the seed only bounds the search: still exact
    double s2 = 0;
    const int s = index.Seed(x, &s2);
    EXPECT_NEAR((pts[s] - x).squaredNorm(), s2, 1e-6);
    // Inside the grid the seed is near the cell centre's nearest point: within about two cell
    // diagonals of the true distance.
    if (x.cwiseAbs().maxCoeff() < 1 + margin)
      far_off += std::sqrt(s2) > std::sqrt(best) + 2 * std::sqrt(3.0) * cell;
  }
  EXPECT_EQ(far_off, 0);
  EXPECT_EQ(index.Nearest({5, 5, 5}, nullptr, 0.01), -1);  // the radius still holds with a grid
  EXPECT_THROW(PointIndex(pts, 0, 0.1), Error);
}

TEST(PointIndex, NearestFacingMatchesBruteForce) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g;
  std::vector<Eigen::Vector3d> pts(3000), normals(3000);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    pts[i] = {u(rng), u(rng), u(rng)};
    normals[i] = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  }
  for (const int cells : {0, 16}) {
    const PointIndex index(pts, normals, cells, 0.2);
    ASSERT_TRUE(index.has_normals());
    const double min_dot = std::cos(60 * kDeg), max_d2 = 0.3 * 0.3;
    int found = 0;
    for (int q = 0; q < 300; ++q) {
      const Eigen::Vector3d x(u(rng), u(rng), u(rng));
      const Eigen::Vector3d n = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
      double best = max_d2;
      int truth = -1;
      for (std::size_t j = 0; j < pts.size(); ++j) {
        if (normals[j].dot(n) < min_dot) continue;
        if (const double d = (pts[j] - x).squaredNorm(); d < best)
          best = d, truth = static_cast<int>(j);
      }
      double d2 = -1;
      const int i = index.NearestFacing(x, n, min_dot, max_d2, &d2);
      ASSERT_EQ(i < 0, truth < 0) << "query " << q;
      if (truth < 0) continue;
      ++found;
      EXPECT_NEAR(d2, best, 1e-6);
      EXPECT_GE(normals[i].dot(n), min_dot - 1e-6);
    }
    EXPECT_GT(found, 250);  // the radius bounds some queries, not most
  }
  EXPECT_THROW(PointIndex(pts).NearestFacing(pts[0], normals[0], 0.5, 1.0), Error);
  EXPECT_THROW(PointIndex(pts, std::span(normals).first(10), 0, 0.1), Error);
}

TEST(MeshSurface, ClosestPointMatchesBruteForce) {
  const Mesh mesh = AsymmetricMesh();
  EmbreeDevice device;
  const MeshSurface surface(device, mesh);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.15, 0.15);
  for (int q = 0; q < 200; ++q) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    double best = 1e9;
    for (const auto& t : mesh.triangles)
      best = std::min(best,
                      (ClosestPointOnTriangle(x,
                                              mesh.vertices[t[0]].cast<double>(),
                                              mesh.vertices[t[1]].cast<double>(),
                                              mesh.vertices[t[2]].cast<double>()) -
                       x)
                          .norm());
    EXPECT_NEAR(surface.Closest(x).distance, best, 1e-6);
  }
}

TEST(Measures, AddSKnownAnswers) {
  // A sphere of radius 0.1 shifted by d = 1 cm: each point's distance to the sphere is
  // |x + t| - r ~ d |cos theta|, whose mean over the sphere is d / 2.
  const Mesh sphere = MakeSphere(0.1, 128, 64);
  EmbreeDevice device;
  const AlignModel m =
      PrepareModel(device, sphere, ComputeMeshStats(sphere), {}, {}, {.samples = 40000});
  EXPECT_LT(AddSError(m, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity()), 1e-6);
  const Eigen::Isometry3d shift = Pose(0, Eigen::Vector3d::UnitZ(), {0.01, 0, 0});
  EXPECT_NEAR(AddSError(m, shift, Eigen::Isometry3d::Identity()), 0.005, 0.0006);
  // Any rotation about the centre leaves a sphere on itself: ADD-S ~ the sampling spacing.
  EXPECT_LT(
      AddSError(m, Pose(70, {1, 2, 3}, Eigen::Vector3d::Zero()), Eigen::Isometry3d::Identity()),
      0.0012);
  EXPECT_TRUE(IsRotationallySymmetric(m, Diameter(m.samples.points)));
  EXPECT_NEAR(Diameter(m.samples.points), 0.2, 0.002);
  EXPECT_NEAR(RotationErrorRad(Pose(30, {0, 1, 1}, Eigen::Vector3d::Zero()).linear(),
                               Eigen::Matrix3d::Identity()),
              30 * kDeg,
              1e-9);
  const Mesh asym = AsymmetricMesh();
  const AlignModel a = PrepareModel(device, asym, ComputeMeshStats(asym), {}, {});
  EXPECT_FALSE(IsRotationallySymmetric(a, Diameter(a.samples.points)));
}

TEST(Align, WholeModelRoughAndIcpRecoverAKnownTransform) {
  std::string name;
  const Mesh mesh = TestMesh(&name);
  EmbreeDevice device;
  // Model B is model A moved by a known pose; its lattice moved with it (as a rotated release).
  const Eigen::Isometry3d truth = Pose(117, {0.3, -0.8, 0.5}, {0.2, -0.1, 0.05});
  Mesh moved = mesh;
  moved.Transform(Eigen::Affine3d(truth.matrix()));
  std::vector<Eigen::Vector3d> dirs;
  for (const auto& d : ViewDirections()) dirs.push_back(truth.linear() * d);
  const AlignModel a = PrepareModel(device, mesh, ComputeMeshStats(mesh), {}, IndexBags());
  const AlignModel b = PrepareModel(device, moved, ComputeMeshStats(moved), dirs, IndexBags());
  const AlignSource src = WholeModelSource(a, 7, 0.0);
  // The rough stage alone (the paper's: the first view by shared words) finds view 7's pose.
  const RoughCandidate rough = RoughAlign(src, b, {});
  EXPECT_EQ(rough.view, 7) << name;
  EXPECT_GT(rough.overlap, 0.9) << name;
  // Ours (more views, symmetry restarts) may start from another hypothesis; it ends on the truth.
  const AlignResult r = Align(src, b);
  const double diameter = Diameter(a.samples.points);
  EXPECT_LT(RotationErrorRad(r.transform.linear(), truth.linear()), 2 * kDeg) << name;
  EXPECT_LT((r.transform.translation() - truth.translation()).norm(), 0.01 * diameter) << name;
  EXPECT_LT(AddSError(b, r.transform, truth), 0.005 * diameter) << name;
  EXPECT_GT(r.icp.inlier_fraction, 0.75) << name;  // the trimmed share (0.8), nearly all inliers
}

// A noisy sensor view of the mesh posed by `pose`, from `centre` at 0.7 m.
std::vector<DepthFrame> SensorScan(const Mesh& mesh,
                                   const Eigen::Isometry3d& pose,
                                   const Eigen::Vector3d& centre) {
  Mesh posed = mesh;
  posed.Transform(Eigen::Affine3d(pose.matrix()));
  const EmbreeScene scene(posed);
  const MeshStats stats = ComputeMeshStats(posed);
  const PinholeIntrinsics k;
  const Eigen::Isometry3d cam =
      LookAt(stats.sphere_center + 0.7 * centre.normalized(), stats.sphere_center);
  SensorNoise noise;
  noise.enabled = true;
  return {{RenderSensorView(scene, k, cam, noise, 1), k, cam}};
}

QueryCap CapOf(const std::vector<DepthFrame>& frames) {
  QueryCap q;  // no codebook needed: the centroid and the centre direction
  q.points = BackProject(frames[0], 2);
  for (const auto& p : q.points) q.centroid += p;
  q.centroid /= static_cast<double>(q.points.size());
  q.center_direction = (frames[0].camera_to_world.translation() - q.centroid).normalized();
  return q;
}

// One noisy sensor view of the test mesh posed by a fixed pose, as a source, with its model.
struct PartialView {
  std::string name;
  AlignModel m;
  AlignSource src;
  Eigen::Isometry3d truth;  // source -> model
  double diameter = 0;
};
PartialView MakePartialView(const EmbreeDevice& device) {
  PartialView v;
  const Mesh mesh = TestMesh(&v.name);
  v.m = PrepareModel(device, mesh, ComputeMeshStats(mesh), {}, {});
  const Eigen::Isometry3d pose = Pose(40, {1, 1, 0}, {0.3, 0.1, 0});  // model -> world
  const auto frames = SensorScan(mesh, pose, {0.2, -1, 0.4});
  v.src = ScanSource(frames, CapOf(frames));
  v.truth = pose.inverse();
  v.diameter = Diameter(v.m.samples.points);
  return v;
}

TEST(Align, IcpOnAPartialNoisyViewConverges) {
  EmbreeDevice device;
  const PartialView view = MakePartialView(device);
  const std::string& name = view.name;
  const AlignModel& m = view.m;
  const AlignSource& src = view.src;
  const Eigen::Isometry3d truth = view.truth;
  const double diameter = view.diameter;
  // Start 8 degrees and 1 cm off: clearly off (the generated fallback mesh is larger than the mug).
  const Eigen::Isometry3d start = Pose(8, {0.2, 1, -0.3}, {0.01, 0, 0}) * truth;
  // The generated fallback is three overlapping boxes whose buried faces are sampled too, so
  // ICP ends less tight on it than on the mug; it must still land below where it started. On
  // the mug: 1.45 mm = 0.012 diameters with the sensor's noise correlated over ~5 px (a patch
  // of it tilts the surface, which ICP cannot average away as it does independent pixels').
  const double converged = name == "ycb mug" ? 0.015 : 0.02;
  ASSERT_GT(AddSError(m, start, truth), 0.02 * diameter);
  const IcpResult r = Icp(src.icp_points, m, start, {});
  EXPECT_LT(AddSError(m, r.transform, truth), converged * diameter) << name;
  EXPECT_LT(r.rms_m, 0.002) << name;
  // The scan's size: one view of an object sees its silhouette in full, its depth cut short.
  const ScanSize size = EstimateScanSize(src.points.points, src.center_direction);
  const double radius = m.radius_m;
  EXPECT_GT(size.estimate_m, 0.6 * radius) << name;
  EXPECT_LT(size.estimate_m, 1.05 * radius) << name;
}

// The pipeline aligns a neighbour's second bracketing scale by ICP from the first scale's pose
// (PlanOptions::reuse_alignment), an approximation. With the scan at 0.8 and 1.25 times the
// model's size (no pose fits exactly) the refined fit is within 35% of a full alignment's
// (measured 1.03 / 1.28 times on the mug with the structured-light sensor, 1.04-1.18 with the
// harsh one), and ICP never ends worse than its start. The rotations are printed:
// on the YCB mug the full alignment turns the mis-sized scan 2.30 / 3.14 rad from the truth and
// the refined pose 1.19 / 0.18 rad; on the generated mesh 0.005 / 0.008 against 0.07 / 0.12.
TEST(Align, RefineFromTheNeighbouringScalesPoseFitsNearlyAsTheFullAlignment) {
  EmbreeDevice device;
  const PartialView view = MakePartialView(device);
  const AlignResult at1 = Align(view.src, view.m);
  ASSERT_LT(AddSError(view.m, at1.transform, view.truth), 0.05 * view.diameter) << view.name;
  auto turn_from_truth = [&](const Eigen::Isometry3d& t) {
    return Eigen::AngleAxisd(t.linear() * view.truth.linear().transpose()).angle();
  };
  for (const double s : {0.8, 1.25}) {
    const AlignSource scaled = ScaledSource(view.src, 1 / s);
    const Eigen::Isometry3d start = PoseAtScale(at1.transform, view.src.centroid, 1, 1 / s);
    // The scaled centroid lands where the unscaled one did, the rotation the same.
    EXPECT_LT((start * scaled.centroid - at1.transform * view.src.centroid).norm(), 1e-12);
    EXPECT_TRUE(start.linear().isApprox(at1.transform.linear(), 1e-15));
    const AlignResult refined = Refine(scaled, view.m, start);
    const AlignResult full = Align(scaled, view.m);
    std::cout << view.name << " at " << s << ": turn from the truth refined "
              << turn_from_truth(refined.transform) << " rad (cost " << refined.icp.robust_cost_m
              << " m), aligned in full " << turn_from_truth(full.transform) << " rad (cost "
              << full.icp.robust_cost_m << " m)\n";
    EXPECT_LT(refined.icp.robust_cost_m, 1.35 * full.icp.robust_cost_m) << view.name << " " << s;
    AlignOptions none;
    none.icp.max_iterations = 0;
    EXPECT_LE(refined.icp.robust_cost_m, Refine(scaled, view.m, start, none).icp.robust_cost_m);
  }
}

TEST(Align, SymmetryRestartRecoversAHalfTurnedStart) {
  // A partial view of a nearly symmetric shape: a start turned 180 deg about one of the model's
  // principal axes fits almost as well locally, so ICP from it stays turned; the restarts
  // (turns of the model's principal frame, screened by short ICPs) find the true pose.
  EmbreeDevice device;
  const PartialView v = MakePartialView(device);
  for (int axis = 0; axis < 3; ++axis) {
    Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
    turn.linear() =
        Eigen::AngleAxisd(std::numbers::pi, v.m.principal_axes.col(axis)).toRotationMatrix();
    turn.translation() = v.m.center_of_mass - turn.linear() * v.m.center_of_mass;
    const Eigen::Isometry3d start = Pose(5, {0.3, 1, 0.2}, {0.003, 0, 0}) * turn * v.truth;
    const std::vector<Eigen::Isometry3d> starts = {start};
    AlignOptions with;  // the defaults: 24 turns
    AlignOptions without = with;
    without.symmetry_turns = 0;
    const StartChoice turned = SelectStart(v.src, v.m, starts, with);
    const StartChoice kept = SelectStart(v.src, v.m, starts, without);
    EXPECT_EQ(turned.start, 0);
    EXPECT_LE(turned.score_m, kept.score_m) << v.name << " axis " << axis;
    // The selection is by residual alone: it fits about as well as the same start without the
    // half turn (the same 5 deg / 3 mm off the truth, and the same short ICPs).
    const Eigen::Isometry3d unturned = Pose(5, {0.3, 1, 0.2}, {0.003, 0, 0}) * v.truth;
    EXPECT_LT(
        turned.score_m,
        1.1 * SelectStart(v.src, v.m, std::vector<Eigen::Isometry3d>{unturned}, without).score_m)
        << v.name << " axis " << axis;
    // On the mug that fit is the true pose. (The generated fallback, three overlapping boxes with
    // buried faces sampled, has turned poses that fit as well: there only the residual is checked.)
    if (v.name == "ycb mug") {
      const IcpResult fine = Icp(v.src.icp_points, v.m, turned.pose, {});
      EXPECT_LT(AddSError(v.m, fine.transform, v.truth), 0.01 * v.diameter)
          << v.name << " axis " << axis;
    }
    // ICP alone keeps the half turn about the first axis (else the test shows nothing).
    if (axis == 0) {
      const Eigen::Isometry3d plain = Icp(v.src.icp_points, v.m, start, {}).transform;
      EXPECT_GT(AddSError(v.m, plain, v.truth), 0.03 * v.diameter) << v.name;
    }
  }
  EXPECT_THROW(SelectStart(v.src, v.m, std::vector<Eigen::Isometry3d>{}, AlignOptions{}), Error);
  // No points to score with: an error, not start -1 (Align indexed its candidates with it).
  AlignOptions no_points;
  no_points.select_points = 0;
  EXPECT_THROW(SelectStart(v.src, v.m, std::vector<Eigen::Isometry3d>{v.truth}, no_points), Error);
}

// Align's selection and fine stage from the caller's start (the pipeline's align_seed: the
// verification's pose): a start half turned and 5 deg / 3 mm off ends as well as the full
// alignment, the chosen start reported.
TEST(Align, FromAGivenStartTheTurnsAndFineStageFitAsTheFullAlignment) {
  EmbreeDevice device;
  const PartialView v = MakePartialView(device);
  Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
  turn.linear() = Eigen::AngleAxisd(std::numbers::pi, v.m.principal_axes.col(0)).toRotationMatrix();
  turn.translation() = v.m.center_of_mass - turn.linear() * v.m.center_of_mass;
  const Eigen::Isometry3d start = Pose(5, {0.3, 1, 0.2}, {0.003, 0, 0}) * turn * v.truth;
  const AlignResult seeded =
      AlignFromStarts(v.src, v.m, std::vector<Eigen::Isometry3d>{start}, AlignOptions{});
  const AlignResult full = Align(v.src, v.m);
  EXPECT_TRUE(seeded.best.transform.isApprox(start, 1e-15));
  EXPECT_LT(seeded.icp.robust_cost_m, 1.1 * full.icp.robust_cost_m) << v.name;
  if (v.name == "ycb mug") {
    EXPECT_LT(AddSError(v.m, seeded.transform, v.truth), 0.01 * v.diameter);
  }
  // Without the turns the half-turned start stays turned (else the test shows nothing).
  AlignOptions no_turns;
  no_turns.symmetry_turns = 0;
  no_turns.principal_axes_starts = false;
  const AlignResult kept =
      AlignFromStarts(v.src, v.m, std::vector<Eigen::Isometry3d>{start}, no_turns);
  EXPECT_GT(kept.icp.robust_cost_m, seeded.icp.robust_cost_m) << v.name;
  EXPECT_THROW(AlignFromStarts(v.src, v.m, std::vector<Eigen::Isometry3d>{}), Error);
}

TEST(Align, TrimmedIcpResistsOutliers) {
  const Mesh mesh = AsymmetricMesh();
  EmbreeDevice device;
  const AlignModel m = PrepareModel(device, mesh, ComputeMeshStats(mesh), {}, {});
  const Eigen::Isometry3d truth = Pose(25, {0, 0, 1}, {0.02, 0, 0});  // source -> model
  // Source: model samples moved by truth^-1, plus 25% clutter points with random normals.
  OrientedPoints src = Subsample(m.samples, 600).Transformed(truth.inverse());
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-0.15, 0.15);
  std::normal_distribution<double> g;
  for (int i = 0; i < 200; ++i) {
    src.points.push_back(truth.inverse() * Eigen::Vector3d(u(rng), u(rng), 0.1 + std::abs(u(rng))));
    src.normals.push_back(Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized());
  }
  const Eigen::Isometry3d start = Pose(6, {1, 0, 0}, {0, 0.005, 0}) * truth;
  const double diameter = Diameter(m.samples.points);
  IcpOptions trimmed;
  trimmed.trim = 0.7;
  trimmed.max_iterations = 50;
  IcpOptions plain = trimmed;
  plain.trim = 1.0;
  const IcpResult rt = Icp(src, m, start, trimmed);
  const double e_trimmed = AddSError(m, rt.transform, truth);
  const double e_plain = AddSError(m, Icp(src, m, start, plain).transform, truth);
  EXPECT_LT(e_trimmed, 0.005 * diameter);
  EXPECT_LT(e_trimmed, 0.5 * e_plain);
}

TEST(Align, RobustCostCountsPointsWithoutAFit) {
  const Mesh mesh = AsymmetricMesh();
  EmbreeDevice device;
  const AlignModel m = PrepareModel(device, mesh, ComputeMeshStats(mesh), {}, {});
  IcpOptions score_only;
  score_only.max_iterations = 0;  // the figures at the given pose
  const double tau = score_only.inlier_radius_fraction * m.radius_m;
  const OrientedPoints fit = Subsample(m.samples, 400);
  const IcpResult exact = Icp(fit, m, Eigen::Isometry3d::Identity(), score_only);
  EXPECT_LT(exact.robust_cost_m, 1e-6);
  // Half the points far away: each costs the cap.
  OrientedPoints far = fit;
  for (std::size_t i = 0; i < far.size(); i += 2) far.points[i] += Eigen::Vector3d(1, 0, 0);
  EXPECT_NEAR(
      Icp(far, m, Eigen::Isometry3d::Identity(), score_only).robust_cost_m, 0.5 * tau, 1e-6);
  // Half the normals turned 90 deg: no compatible pair, the cap again; the trimmed mean over
  // the compatible pairs cannot see it (why Align selects by the robust cost).
  OrientedPoints turned = fit;
  for (std::size_t i = 0; i < turned.size(); i += 2)
    turned.normals[i] = turned.normals[i].unitOrthogonal();
  const IcpResult half = Icp(turned, m, Eigen::Isometry3d::Identity(), score_only);
  EXPECT_NEAR(half.robust_cost_m, 0.5 * tau, 1e-6);
  EXPECT_LT(half.trimmed_mean_m, 1e-6);
}

TEST(Align, AThinClosedWallPairsWithItsNearFace) {
  // A closed plate 1 mm thick, 20 cm across: signed normals, and its samples (about 2 mm
  // apart) put the far face's samples nearer than the near face's for many points on a face.
  const Mesh mesh = MakeBox({0.2, 0.2, 0.001});
  EmbreeDevice device;
  const AlignModel m = PrepareModel(device, mesh, ComputeMeshStats(mesh), {}, {});
  ASSERT_TRUE(m.signed_normals);
  // Points seen on the top face, as a camera above would see it (normals up), at the true pose.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.095, 0.095);
  OrientedPoints top;
  for (int i = 0; i < 500; ++i) {
    top.points.push_back({u(rng), u(rng), 0.0005});
    top.normals.push_back({0, 0, 1});
  }
  IcpOptions facing;
  facing.max_iterations = 0;  // the figures at the true pose
  facing.facing_search_fraction = 0.05;
  IcpOptions nearest_only = facing;
  nearest_only.facing_search_fraction = 0;
  const IcpResult with = Icp(top, m, Eigen::Isometry3d::Identity(), facing);
  const IcpResult without = Icp(top, m, Eigen::Isometry3d::Identity(), nearest_only);
  const double tau = facing.inlier_radius_fraction * m.radius_m;
  // Every point pairs with the near face: the inlier share at the trim's ceiling, the cost of
  // the sample spacing alone. Without the search, the points whose nearest sample is
  // underneath count as misses (the cap each).
  EXPECT_GT(with.inlier_fraction, facing.trim - 0.01);
  EXPECT_LT(with.robust_cost_m, 0.2 * tau);
  EXPECT_LT(without.inlier_fraction, with.inlier_fraction - 0.1);
  EXPECT_GT(without.robust_cost_m, with.robust_cost_m + 0.1 * tau);
  std::cout << "thin plate: inlier share " << with.inlier_fraction << " against "
            << without.inlier_fraction << " nearest only, cost " << with.robust_cost_m / tau
            << " against " << without.robust_cost_m / tau << " of the cap\n";
}

TEST(Align, StartHypothesesDropRepeatedTurns) {
  EmbreeDevice device;
  const PartialView v = MakePartialView(device);
  const auto rots = AxisRotations();
  Eigen::Isometry3d turn =
      Eigen::Isometry3d::Identity();  // one of the 24 turns of the model's principal frame
  turn.linear() = v.m.principal_axes * rots[5] * v.m.principal_axes.transpose();
  turn.translation() = v.m.center_of_mass - turn.linear() * v.m.center_of_mass;
  const Eigen::Isometry3d other = Pose(37, {1, -2, 0.5}, {0.01, 0, 0}) * v.truth;
  // The second start is a turn of the first: all its 24 turned poses repeat the first's.
  const std::vector<Eigen::Isometry3d> starts = {v.truth, turn * v.truth, other};
  const auto hypotheses = StartHypotheses(v.src, v.m, starts, AlignOptions{});
  ASSERT_EQ(hypotheses.size(), 48u);
  EXPECT_EQ(std::count_if(
                hypotheses.begin(), hypotheses.end(), [](const auto& h) { return h.first == 0; }),
            24);
  EXPECT_EQ(std::count_if(
                hypotheses.begin(), hypotheses.end(), [](const auto& h) { return h.first == 2; }),
            24);
  AlignOptions no_turns;
  no_turns.symmetry_turns = 0;
  EXPECT_EQ(StartHypotheses(v.src, v.m, starts, no_turns).size(), 3u);
}

TEST(Align, BaselinesRunAndAxisRotationsAreTheCubeGroup) {
  const auto rots = AxisRotations();
  ASSERT_EQ(rots.size(), 24u);
  for (std::size_t i = 0; i < rots.size(); ++i) {
    EXPECT_NEAR(rots[i].determinant(), 1.0, 1e-12);
    for (std::size_t j = 0; j < i; ++j) EXPECT_FALSE(rots[i].isApprox(rots[j]));
  }
  // Principal axes + 4 flips on the whole model recovers a rotation of an asymmetric shape.
  const Mesh mesh = AsymmetricMesh();
  EmbreeDevice device;
  const Eigen::Isometry3d truth = Pose(100, {1, 2, -1}, {0.1, 0, 0});
  Mesh moved = mesh;
  moved.Transform(Eigen::Affine3d(truth.matrix()));
  const AlignModel a = PrepareModel(device, mesh, ComputeMeshStats(mesh), {}, {});
  const AlignModel b = PrepareModel(device, moved, ComputeMeshStats(moved), {}, {});
  const AlignResult r = AlignPrincipalAxes(WholeModelSource(a, 0, 0.0), b);
  EXPECT_LT(AddSError(b, r.transform, truth), 0.01 * Diameter(a.samples.points));
}

// The scan source from frames prepared once (the query cap's) is the per-call one.
TEST(Align, ScanSourceFromPreparedFramesIsTheSame) {
  const Mesh mesh = AsymmetricMesh();
  const auto frames = SensorScan(mesh, Pose(25, {0, 1, 1}, {0.1, 0, 0.2}), {0.3, -1, 0.5});
  const QueryCap q = CapOf(frames);
  const AlignSource a = ScanSource(frames, q);
  const AlignSource b = ScanSource(PrepareScanFrames(frames), q);
  ASSERT_GT(a.points.size(), 100u);
  EXPECT_EQ(a.points.points, b.points.points);
  EXPECT_EQ(a.points.normals, b.points.normals);
  EXPECT_EQ(a.icp_points.points, b.icp_points.points);
  EXPECT_EQ(a.cameras.size(), b.cameras.size());
}

// Each options struct refuses a bad value naming its field and the value, and the entry points
// refuse it before any work (an empty model and source would otherwise be read).
TEST(Align, OptionsValidateNamesTheFieldAndTheEntryPointsRefuseFirst) {
  auto refused = [](const auto& validate, const std::string& field, const std::string& value) {
    try {
      validate();
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
      const std::string what = e.what();
      EXPECT_NE(what.find(field + " = " + value), std::string::npos) << what;
      return;
    }
    ADD_FAILURE() << field << " = " << value << " was accepted";
  };
  EXPECT_NO_THROW(ModelPrepOptions{}.Validate());
  EXPECT_NO_THROW(SourceOptions{}.Validate());
  EXPECT_NO_THROW(RoughOptions{}.Validate());
  EXPECT_NO_THROW(IcpOptions{}.Validate());
  EXPECT_NO_THROW(AlignOptions{}.Validate());

  ModelPrepOptions prep;
  prep.samples = 0;
  refused([&] { prep.Validate(); }, "ModelPrepOptions.samples", "0");
  refused(
      [&] {
        PrepareModel(EmbreeDevice(), MakeBox({0.1, 0.1, 0.1}), {}, {}, {}, prep);
      },
      "ModelPrepOptions.samples",
      "0");

  SourceOptions source;
  source.stride = 0;
  refused([&] { source.Validate(); }, "SourceOptions.stride", "0");
  refused([&] { WholeModelSource(AlignModel{}, 0, 0, source); }, "SourceOptions.stride", "0");

  // The two divisors: the silhouette grid's cells per radius, the coarse roll step.
  RoughOptions rough;
  rough.grid_cells_per_radius = 0;
  refused([&] { rough.Validate(); }, "RoughOptions.grid_cells_per_radius", "0");
  refused([&] { RoughCandidates(AlignSource{}, AlignModel{}, rough); },
          "RoughOptions.grid_cells_per_radius",
          "0");
  rough = {};
  rough.coarse_step_deg = 0;
  refused([&] { rough.Validate(); }, "RoughOptions.coarse_step_deg", "0");
  refused([&] { RoughForViewPeaks(AlignSource{}, AlignModel{}, 0, rough); },
          "RoughOptions.coarse_step_deg",
          "0");

  IcpOptions icp;
  icp.trim = 1.5;
  refused([&] { icp.Validate(); }, "IcpOptions.trim", "1.5");
  refused([&] { AlignCentroid(AlignSource{}, AlignModel{}, icp); }, "IcpOptions.trim", "1.5");
  icp = {};
  icp.facing_search_fraction = -0.1;
  refused([&] { icp.Validate(); }, "IcpOptions.facing_search_fraction", "-0.1");

  AlignOptions align;
  align.select_points = 0;
  refused([&] { align.Validate(); }, "AlignOptions.select_points", "0");
  refused([&] { Align(AlignSource{}, AlignModel{}, align); }, "AlignOptions.select_points", "0");
  align = {};
  align.rough.coarse_step_deg = -5;  // nested structs are checked too
  refused([&] { Align(AlignSource{}, AlignModel{}, align); }, "RoughOptions.coarse_step_deg", "-5");
}

}  // namespace
}  // namespace capgrasp::align
