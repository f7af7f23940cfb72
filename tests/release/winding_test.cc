// Winding blindness: a release built from meshes and from their face-reversed (and half
// reversed) copies holds the same model statistics, stored meshes, views, bags and grasps, and
// a scan aligns to the copy as to the original; the stages that read raw meshes (alignment,
// grasp contacts, cross-tests, dynamics' mass and contacts, scan normals) turn normals by the
// mesh's own closed volume, by geometry or by the camera, never by the file's winding. Generated
// meshes always; the YCB mug, a closed psb-subset model and a CAPOD model when ../shared/data is
// there.
#include <gtest/gtest.h>

#include <map>
#include <random>

#include "capgrasp/align/aligner.h"
#include "capgrasp/align/measures.h"
#include "capgrasp/align/oriented_points.h"
#include "capgrasp/dynamics/dynamic_grasp.h"
#include "capgrasp/dynamics/mass_properties.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/geometry/load.h"
#include "capgrasp/geometry/repair.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/grasp/planner.h"
#include "capgrasp/grasp/transfer.h"
#include "capgrasp/hand/hand_model.h"
#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/query/scan_cap.h"
#include "capgrasp/store/features_store.h"
#include "capgrasp/store/grasps_store.h"
#include "capgrasp/store/release_store.h"
#include "capgrasp/views/camera.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/sensor.h"
#include "capgrasp/views/viewpoints.h"
#include "test_support.h"

namespace capgrasp {
namespace {

// A mug-like closed mesh (a cylinder with a box handle) and a small box, made in code.
std::vector<std::pair<std::string, Mesh>> GeneratedModels() {
  Mesh mug = MakeCylinder(0.04, 0.1, 32);
  Mesh handle = MakeBox({0.03, 0.012, 0.06});
  handle.Transform(Eigen::Affine3d(Eigen::Translation3d(0.05, 0, 0)));
  mug.Append(handle);
  return {{"mug", mug}, {"box", MakeBox({0.08, 0.05, 0.03})}};
}

void ExpectSameStats(const MeshStats& a, const MeshStats& b, const std::string& what) {
  EXPECT_EQ(a.num_vertices, b.num_vertices) << what;
  EXPECT_EQ(a.num_triangles, b.num_triangles) << what;
  EXPECT_EQ(a.surface_area_m2, b.surface_area_m2) << what;
  EXPECT_EQ(a.volume_m3, b.volume_m3) << what;
  EXPECT_EQ(a.closed, b.closed) << what;
  EXPECT_EQ(a.solid_center_of_mass, b.solid_center_of_mass) << what;
  EXPECT_EQ(a.center_of_mass, b.center_of_mass) << what;
  EXPECT_EQ(a.aabb_min, b.aabb_min) << what;
  EXPECT_EQ(a.aabb_max, b.aabb_max) << what;
  EXPECT_EQ(a.obb.axes, b.obb.axes) << what;
  EXPECT_EQ(a.obb.size, b.obb.size) << what;
  EXPECT_EQ(a.sphere_center, b.sphere_center) << what;
  EXPECT_EQ(a.sphere_radius_m, b.sphere_radius_m) << what;
  EXPECT_EQ(a.max_vertex_distance_m, b.max_vertex_distance_m) << what;
}

// A noiseless Omega = pi scan (ring of cameras) of `mesh` in a fixed pose.
std::vector<DepthFrame> Scan(const EmbreeDevice& device,
                             const Mesh& mesh,
                             const MeshStats& stats,
                             const Eigen::Isometry3d& pose) {
  Mesh posed = mesh;
  posed.Transform(Eigen::Affine3d(pose.matrix()));
  const EmbreeScene scene(device, posed);
  const PinholeIntrinsics intrinsics;
  const Eigen::Vector3d target = pose * stats.sphere_center;
  std::vector<DepthFrame> frames;
  for (const auto& d :
       RingCameraDirections(Eigen::Vector3d(0.3, -0.5, 0.8).normalized(), SolidAngle::kPi)) {
    const Eigen::Isometry3d camera = LookAt(target + 0.6 * d, target);
    frames.push_back({RenderSensorView(scene, intrinsics, camera, {}, 1), intrinsics, camera});
  }
  return frames;
}

// Builds one release over every model, its face-reversed copy and (for the first) a copy with
// half its faces reversed, and compares each copy with its original.
void ExpectWindingBlind(const std::vector<std::pair<std::string, Mesh>>& models) {
  const auto dir = testing::ScratchDir("in");
  for (std::size_t i = 0; i < models.size(); ++i) {
    const auto& [name, mesh] = models[i];
    testing::WriteOff(mesh, dir / (name + ".off"));
    testing::WriteOff(FaceReversed(mesh), dir / (name + "_reversed.off"));
    if (i == 0) testing::WriteOff(testing::HalfReversed(mesh, 17), dir / (name + "_half.off"));
  }
  const auto db = testing::ScratchDir("out") / "r.db";
  std::string out;
  ASSERT_EQ(testing::RunCommand(
                (testing::BinaryDir() / "builder/capgrasp-build").string() + " --input " +
                    dir.string() + " --out " + db.string() +
                    " --units unitless --view-size 96 --scales 1 --codebook-method kmeans"
                    " --codebook-words 24 --grasps-per-instance 3 --grasp-trials 60 --jobs 2"
                    " --quiet",
                &out),
            0)
      << out;
  auto release = store::ReleaseStore::OpenReadOnly(db);
  std::map<std::string, store::ModelRecord> by_name;
  for (const auto& m : release.Models()) by_name[m.name] = m;
  ASSERT_EQ(by_name.size(), 2 * models.size() + 1) << out;
  const auto bags = store::LoadAllViewBags(release.db());
  const auto codebook = store::LoadCodebook(release.db());
  ASSERT_TRUE(codebook.has_value());
  const Quantiser quantiser(*codebook);
  const EmbreeDevice device("threads=1");
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(0.01, -0.02, 0.03);

  for (std::size_t i = 0; i < models.size(); ++i) {
    const std::string name = models[i].first;
    const store::ModelRecord& original = by_name.at(name);
    const Mesh original_mesh = release.LoadMesh(original.model_id);
    const auto original_repair = release.Repair(original.model_id);
    ASSERT_TRUE(original_repair.has_value()) << name;
    const auto original_grasps = store::LoadModelGrasps(release.db(), original.model_id);
    EXPECT_FALSE(original_grasps.empty()) << name;
    const auto original_views = release.Views(original.model_id);
    ASSERT_EQ(original_views.size(), 60u) << name;
    // A scan of the original, aligned to the original's and to each copy's database side.
    const std::vector<Eigen::Vector3d> dirs(ViewDirections().begin(), ViewDirections().end());
    auto align_model = [&](const store::ModelRecord& m, const Mesh& mesh) {
      std::vector<Bag> b(kNumViews);
      for (const auto& vb : bags.at(m.model_id)) b.at(vb.view_index) = vb.bag;
      return align::PrepareModel(device, mesh, m.stats, dirs, b);
    };
    const auto frames = Scan(device, original_mesh, original.stats, pose);
    const QueryCap query = BuildQueryCap(frames, quantiser);
    const align::AlignSource source = align::ScanSource(frames, query);
    const align::AlignModel reference_model = align_model(original, original_mesh);
    const align::AlignResult reference = align::Align(source, reference_model);
    EXPECT_LT(align::AddSError(reference_model, reference.transform, pose.inverse()),
              0.1 * align::Diameter(reference_model.samples.points))
        << name << ": the scan does not align to its own model";

    std::vector<std::string> copies = {name + "_reversed"};
    if (i == 0) copies.push_back(name + "_half");
    for (const std::string& copy_name : copies) {
      SCOPED_TRACE(copy_name);
      const store::ModelRecord& copy = by_name.at(copy_name);
      ExpectSameStats(original.stats, copy.stats, copy_name);
      const Mesh copy_mesh = release.LoadMesh(copy.model_id);
      EXPECT_EQ(copy_mesh.vertices, original_mesh.vertices);
      EXPECT_EQ(copy_mesh.triangles, original_mesh.triangles);
      // The repair saw the other winding: a reversed copy had every face the other way round.
      const auto repair = release.Repair(copy.model_id);
      ASSERT_TRUE(repair.has_value());
      EXPECT_EQ(repair->components, original_repair->components);
      EXPECT_EQ(repair->closed_components, original_repair->closed_components);
      if (copy_name.ends_with("_reversed") && original_repair->duplicate_faces == 0) {
        EXPECT_EQ(repair->faces_flipped + original_repair->faces_flipped,
                  original.stats.num_triangles);
      }
      if (copy_name.ends_with("_half")) {
        EXPECT_GT(repair->components_made_consistent, 0u);
      }
      // Views and bags.
      const auto views = release.Views(copy.model_id);
      ASSERT_EQ(views.size(), original_views.size());
      for (std::size_t v = 0; v < views.size(); ++v)
        EXPECT_EQ(views[v].image_png, original_views[v].image_png) << "view " << v;
      const auto& a = bags.at(original.model_id);
      const auto& b = bags.at(copy.model_id);
      ASSERT_EQ(a.size(), b.size());
      for (std::size_t v = 0; v < a.size(); ++v)
        EXPECT_TRUE(a[v].bag == b[v].bag) << "bag of view " << a[v].view_index;
      // Grasps: same seed, same epsilons and poses.
      const auto grasps = store::LoadModelGrasps(release.db(), copy.model_id);
      ASSERT_EQ(grasps.size(), original_grasps.size());
      for (std::size_t g = 0; g < grasps.size(); ++g) {
        EXPECT_EQ(grasps[g].grasp.result.quality.epsilon,
                  original_grasps[g].grasp.result.quality.epsilon);
        EXPECT_TRUE(grasps[g].grasp.palm_pose.isApprox(original_grasps[g].grasp.palm_pose, 0));
      }
      // Alignment.
      const align::AlignResult r = align::Align(source, align_model(copy, copy_mesh));
      EXPECT_TRUE(r.transform.isApprox(reference.transform, 0));
      EXPECT_EQ(r.icp.rms_m, reference.icp.rms_m);
    }
  }
}

TEST(Winding, GeneratedMeshesAndTheirReversedCopiesBuildTheSameRelease) {
  ExpectWindingBlind(GeneratedModels());
}

TEST(Winding, SharedMeshesAndTheirReversedCopiesBuildTheSameRelease) {
  CAPGRASP_REQUIRE_SHARED_DATA("ycb/025_mug/model.obj");
  CAPGRASP_REQUIRE_SHARED_DATA("psb-subset/dining_chair9.off");
  CAPGRASP_REQUIRE_SHARED_DATA("capod/class1/m1.obj");
  const auto data = testing::SharedData();
  std::vector<std::pair<std::string, Mesh>> models;
  // The mug (metres); a closed psb-subset model, wound inward in its file (one of the two such);
  // a CAPOD model. Each as loaded.
  models.emplace_back("mug", LoadMesh(data / "ycb/025_mug/model.obj"));
  const Mesh chair =
      LoadMesh(data / "psb-subset/dining_chair9.off", {.units = LengthUnit::kUnitless});
  RepairStats chair_repair;
  ASSERT_TRUE(ComputeMeshStats(RepairMesh(chair, {}, &chair_repair)).closed);
  EXPECT_EQ(chair_repair.faces_flipped, chair.num_triangles());  // every part turned outward
  models.emplace_back("psb", chair);
  models.emplace_back("capod",
                      LoadMesh(data / "capod/class1/m1.obj", {.units = LengthUnit::kUnitless}));
  ExpectWindingBlind(models);
}

// The stages that read a mesh directly take the sign of its normals from its closed volume.
TEST(Winding, RawReversedMeshesGiveTheSameNormalsToAlignmentAndGrasping) {
  const Mesh mug = GeneratedModels()[0].second;
  const Mesh reversed = FaceReversed(mug);
  const EmbreeDevice device("threads=1");
  const MeshStats stats = ComputeMeshStats(mug);
  const align::AlignModel a = align::PrepareModel(device, mug, stats, {}, {});
  const align::AlignModel b = align::PrepareModel(device, reversed, stats, {}, {});
  EXPECT_TRUE(a.signed_normals);
  EXPECT_TRUE(b.signed_normals);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i)
    ASSERT_EQ(a.samples.normals[i], b.samples.normals[i]) << i;
  const Eigen::Vector3d probe(0.0, 0.0, 0.2);
  EXPECT_EQ(a.surface->Closest(probe).normal, b.surface->Closest(probe).normal);
  EXPECT_GT(b.surface->Closest(probe).normal.z(), 0.99);  // the top cap, outward
  // Open (half the faces reversed, not closed): the sign is not trusted.
  EXPECT_FALSE(
      align::PrepareModel(device, testing::HalfReversed(mug, 3), stats, {}, {}).signed_normals);

  // Grasp contacts point into the object whatever the winding (a box: toward its centre).
  const Mesh box = MakeBox({0.06, 0.05, 0.04});
  const HandModel hand = LoadHand("barrett");
  PlannerOptions options;
  options.max_grasps = 3;
  options.max_trials = 60;
  for (const Mesh& m : {box, FaceReversed(box), testing::HalfReversed(box, 9)}) {
    const GraspObject object(m);
    const PlanResult plan = PlanGrasps(hand, object, options);
    ASSERT_FALSE(plan.grasps.empty());
    for (const auto& g : plan.grasps)
      for (const auto& c : g.result.contacts)
        EXPECT_GT(c.contact.normal.dot(-c.contact.point), 0) << "contact normal points outward";
  }
  EXPECT_EQ(GraspObject(box).normal_sign(), 1);
  EXPECT_EQ(GraspObject(FaceReversed(box)).normal_sign(), -1);
  EXPECT_EQ(GraspObject(testing::HalfReversed(box, 9)).normal_sign(), 0);

  // Scan normals face the camera, for the mesh and its reversed copy alike.
  const auto frames_a = Scan(device, mug, stats, Eigen::Isometry3d::Identity());
  const auto frames_b = Scan(device, reversed, stats, Eigen::Isometry3d::Identity());
  const align::OrientedPoints pa = align::BackProjectOriented(frames_a);
  const align::OrientedPoints pb = align::BackProjectOriented(frames_b);
  ASSERT_GT(pa.size(), 100u);
  EXPECT_NEAR(static_cast<double>(pb.size()), static_cast<double>(pa.size()), 0.01 * pa.size());
  // Each frame's points in turn: every normal toward that frame's camera.
  for (const auto* frames : {&frames_a, &frames_b}) {
    std::size_t checked = 0;
    for (const auto& f : *frames) {
      const align::OrientedPoints p =
          align::BackProjectOriented(std::span<const DepthFrame>(&f, 1));
      const Eigen::Vector3d eye = f.camera_to_world.translation();
      for (std::size_t i = 0; i < p.size(); ++i, ++checked)
        ASSERT_GE(p.normals[i].dot(eye - p.points[i]), 0) << i;
    }
    EXPECT_EQ(checked, (frames == &frames_a ? pa : pb).size());
  }
}

// The cross-test and dynamics stages read raw meshes too (a release's neighbours, a mesh file
// given to capgrasp-dynamics): a neighbour's grasp carried onto a mesh and onto its
// face-reversed copy gives the same approach and the same static result (contact normals
// inward, epsilon to rounding); the mass properties are the same, and the ODE test of a grasp
// the same up to the rounding of each triangle's corner order. A
// half-reversed copy is not closed: the mass falls back to the convex hull, and the cross-test's
// contact normals are turned toward the centre.
TEST(Winding, ReversedMeshesGiveTheSameCrossTestsMassAndDynamicTest) {
  const HandModel hand = LoadHand("barrett");
  const Mesh source = MakeBox({0.06, 0.05, 0.04});
  PlannerOptions planner;
  planner.max_grasps = 3;
  planner.max_trials = 60;
  const PlanResult plan = PlanGrasps(hand, GraspObject(source), planner);
  ASSERT_FALSE(plan.grasps.empty());
  // The neighbour: a slightly larger box, so the carried pre-grasps start inside or off it.
  const Mesh target = MakeBox({0.066, 0.054, 0.044});
  const GraspObject original(target), reversed(FaceReversed(target)),
      half(testing::HalfReversed(target, 5));
  EXPECT_EQ(half.normal_sign(), 0);
  const GraspSimulator sim_a(hand, original, {}), sim_b(hand, reversed, {}), sim_h(hand, half, {});
  int closed = 0;
  for (const PlannedGrasp& g : plan.grasps) {
    const TransferResult a = ApproachToContact(sim_a, g.palm_pose, g.pregrasp_dofs);
    const TransferResult b = ApproachToContact(sim_b, g.palm_pose, g.pregrasp_dofs);
    const TransferResult h = ApproachToContact(sim_h, g.palm_pose, g.pregrasp_dofs);
    for (const TransferResult* r : {&b, &h}) {
      SCOPED_TRACE(r == &b ? "face-reversed" : "half-reversed");
      EXPECT_EQ(r->start_collides, a.start_collides);
      EXPECT_EQ(r->travel_m, a.travel_m);
      EXPECT_EQ(r->result.quality.state, a.result.quality.state);
      // The same wrench space. Not always the same contact list: a triangle's corners in the
      // other order round its closest points differently, which reorders the equidistant
      // points of a link face lying on a face before they are merged (measured: 11 against 15
      // contacts, epsilon 1e-15 apart).
      EXPECT_NEAR(r->result.quality.epsilon, a.result.quality.epsilon, 1e-12);
      for (const HandContact& c : r->result.contacts)
        EXPECT_GT(c.contact.normal.dot(-c.contact.point), 0) << "contact normal points outward";
    }
    const TransferResult direct_a = DirectTest(sim_a, g.palm_pose, g.pregrasp_dofs);
    const TransferResult direct_b = DirectTest(sim_b, g.palm_pose, g.pregrasp_dofs);
    EXPECT_NEAR(direct_b.result.quality.epsilon, direct_a.result.quality.epsilon, 1e-12);
    if (a.result.quality.state == ClosureState::kClosed) ++closed;
  }
  EXPECT_GT(closed, 0) << "no carried grasp closed: the comparison tests nothing";

  // Mass properties: the closed mesh integrated, whatever its winding.
  const MassProperties mass_a = ComputeMassProperties(target);
  const MassProperties mass_b = ComputeMassProperties(FaceReversed(target));
  EXPECT_EQ(mass_a.source, MassSource::kClosedMesh);
  EXPECT_EQ(mass_b.source, MassSource::kClosedMesh);
  EXPECT_NEAR(mass_a.volume_m3, 0.066 * 0.054 * 0.044, 1e-9);
  EXPECT_EQ(mass_b.volume_m3, mass_a.volume_m3);
  EXPECT_EQ(mass_b.center_of_mass, mass_a.center_of_mass);
  EXPECT_EQ(mass_b.inertia, mass_a.inertia);
  EXPECT_EQ(ComputeMassProperties(testing::HalfReversed(target, 5)).source,
            MassSource::kConvexHull);

  // The ODE test of a centred power grasp on a cylinder: contact normals from the closest
  // points, mass from the signed volume turned outward.
  const Mesh can = MakeCylinder(0.03, 0.2, 96);
  Eigen::Isometry3d palm = Eigen::Isometry3d::Identity();
  palm.linear().col(0) = Eigen::Vector3d::UnitZ();
  palm.linear().col(1) = Eigen::Vector3d::UnitY();
  palm.linear().col(2) = -Eigen::Vector3d::UnitX();
  palm.translation() = Eigen::Vector3d(0.03 + 1e-4, 0, 0);
  const Eigen::VectorXd open = Eigen::VectorXd::Zero(hand.num_dofs());
  const DynamicGraspResult d_a = RunDynamicGrasp(hand, GraspObject(can), palm, open);
  const DynamicGraspResult d_b = RunDynamicGrasp(hand, GraspObject(FaceReversed(can)), palm, open);
  EXPECT_EQ(d_a.outcome, DynamicOutcome::kForceClosure) << d_a.error;
  EXPECT_EQ(d_b.outcome, d_a.outcome) << d_b.error;
  // Equal up to the rounding of a triangle's corner order: the closest points of (a, c, b)
  // differ in the last bits from those of (a, b, c) and the simulation carries them (measured:
  // epsilon 0.14406 against 0.14462, and 0.14462 again with every triangle's corners rotated,
  // its winding kept).
  EXPECT_NEAR(d_b.quality.epsilon, d_a.quality.epsilon, 0.01 * d_a.quality.epsilon);
  EXPECT_EQ(d_b.steps, d_a.steps);
  ASSERT_FALSE(d_b.contacts.empty());
  for (const HandContact& c : d_b.contacts) {  // into the can: toward its axis
    const Eigen::Vector3d radial(c.contact.point.x(), c.contact.point.y(), 0);
    EXPECT_LT(c.contact.normal.dot(radial), 0) << "contact normal points outward";
  }
  EXPECT_NEAR(d_b.displacement_m, d_a.displacement_m, 1e-5);
  EXPECT_EQ(d_b.mass.inertia, d_a.mass.inertia);
}

}  // namespace
}  // namespace capgrasp
