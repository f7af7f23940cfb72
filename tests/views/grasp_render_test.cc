// Grasp pictures: the scene (object, hand links at the grasp's pose, contacts), where the hand
// lands in the image, the grasp-file reader, and `capgrasp-render grasp` end to end with its
// errors. The grasp is a Barrett closed on a 6 x 6 x 12 cm box from +x (approach -x), values
// from the auto-grasp of the grasp module, written here by hand.
#include "capgrasp/views/grasp_render.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "capgrasp/geometry/load.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/grasp/collision.h"
#include "capgrasp/grasp/planner.h"
#include "capgrasp/store/grasps_store.h"
#include "capgrasp/store/release_parameters.h"
#include "capgrasp/store/release_store.h"
#include "capgrasp/util/error.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/grasp_file.h"
#include "test_support.h"

namespace capgrasp {
namespace {

using Kind = PixelItem::Kind;

// Palm z (approach) = world -x, palm y = world y, palm face 2 mm off the box's +x face.
Eigen::Isometry3d BoxPalmPose() {
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d::UnitZ();
  r.col(1) = Eigen::Vector3d::UnitY();
  r.col(2) = -Eigen::Vector3d::UnitX();
  return Eigen::Translation3d(0.032, 0, 0) * Eigen::Isometry3d(r);
}

const Eigen::Vector4d kFinalDofs(0, 1.55357, 1.55357, 1.55357);

std::vector<GraspContactMark> BoxContacts() {
  const double h = std::sqrt(0.5);
  return {{{-0.03, 0.03, 0.0135}, {h, -h, 0}},
          {{-0.03, 0.03, -0.0365}, {h, -h, 0}},
          {{-0.03, -0.03, 0.0115}, {h, h, 0}}};
}

GraspDrawing BoxGrasp() {
  return {.object = std::make_shared<const Mesh>(MakeBox({0.06, 0.06, 0.12})),
          .palm_pose = BoxPalmPose(),
          .dofs = kFinalDofs,
          .contacts = BoxContacts()};
}

const HandModel& hand() {
  static const HandModel barrett = LoadHand("barrett");  // immutable once loaded
  return barrett;
}

TEST(GraspRender, SceneHasTheObjectTheLinksAndTheContacts) {
  const GraspRenderOptions options;
  const GraspScene g = MakeGraspScene(hand(), LinkMeshes(hand()), BoxGrasp(), options);
  ASSERT_EQ(g.scene.meshes.size(), 1 + hand().links().size());
  EXPECT_EQ(g.mesh_link[0], -1);
  EXPECT_EQ(g.scene.meshes[0].colour, options.object_colour);
  const auto posed = hand().ForwardKinematics(kFinalDofs);
  for (std::size_t m = 1; m < g.scene.meshes.size(); ++m) {
    const int link = g.mesh_link[m];
    EXPECT_TRUE(g.scene.meshes[m].pose.isApprox(BoxPalmPose() * posed[link], 1e-12));
    EXPECT_EQ(g.scene.meshes[m].name, hand().links()[link].name);
  }
  // Palm in the palm colour; fingers 1, 2 and the thumb in the first three finger colours.
  auto colour_of = [&](const char* link) {
    for (std::size_t m = 1; m < g.scene.meshes.size(); ++m) {
      if (g.mesh_link[m] == hand().FindLink(link)) return g.scene.meshes[m].colour;
    }
    ADD_FAILURE() << link;
    return Eigen::Vector3d(-1, -1, -1);
  };
  EXPECT_EQ(colour_of("palm"), options.palm_colour);
  EXPECT_EQ(colour_of("f1_knuckle"), options.finger_colours[0]);
  EXPECT_EQ(colour_of("f1_distal"), options.finger_colours[0]);
  EXPECT_EQ(colour_of("f2_proximal"), options.finger_colours[1]);
  EXPECT_EQ(colour_of("f3_distal"), options.finger_colours[2]);
  // One marker and one outward line per contact; 25% of the box's bounding radius (0.0735 m).
  ASSERT_EQ(g.scene.markers.size(), 3u);
  ASSERT_EQ(g.scene.lines.size(), 3u);
  const double length = 0.25 * std::sqrt(0.03 * 0.03 * 2 + 0.06 * 0.06);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(g.scene.markers[i].position, BoxContacts()[i].point);
    const Eigen::Vector3d out = g.scene.lines[i].b - g.scene.lines[i].a;
    EXPECT_NEAR(out.norm(), length, 1e-3);
    EXPECT_NEAR(out.normalized().dot(-BoxContacts()[i].normal), 1.0, 1e-12);  // away from the box
  }
}

TEST(GraspRender, JointValuesAndBreakawayDecideThePose) {
  GraspDrawing grasp = BoxGrasp();
  Eigen::VectorXd joints = hand().JointValues(kFinalDofs);
  joints[hand().FindJoint("f1_proximal")] = 0.2;
  grasp.joint_values = joints;
  const GraspScene g = MakeGraspScene(hand(), LinkMeshes(hand()), grasp);
  const int link = hand().FindLink("f1_proximal");
  for (std::size_t m = 1; m < g.scene.meshes.size(); ++m) {
    if (g.mesh_link[m] != link) continue;
    EXPECT_TRUE(g.scene.meshes[m].pose.isApprox(
        BoxPalmPose() * hand().LinkPosesFromJoints(joints)[link], 1e-12));
  }
  grasp.joint_values.reset();
  grasp.breakaway_at = {std::nullopt, 0.5, std::nullopt};  // 3 entries for 4 DOFs
  EXPECT_THROW(MakeGraspScene(hand(), LinkMeshes(hand()), grasp), Error);
  grasp.breakaway_at.clear();
  grasp.dofs = Eigen::Vector3d(0, 1, 1);
  EXPECT_THROW(MakeGraspScene(hand(), LinkMeshes(hand()), grasp), Error);
}

TEST(GraspRender, HandPixelsAppearWhereThePalmIs) {
  // From behind the hand (along +x, against the approach): the palm's base is nearest.
  const GraspImage picture =
      RenderGrasp(hand(),
                  BoxGrasp(),
                  {.width = 320, .height = 240, .view_direction = Eigen::Vector3d(1, 0.2, 0.1)});
  const Eigen::Vector3d palm_base = BoxPalmPose() * Eigen::Vector3d(0, 0, -0.06);
  const Eigen::Vector2d px =
      picture.intrinsics.Project(picture.camera_to_object.inverse() * palm_base);
  const PixelItem item = picture.image.ItemAt(static_cast<int>(std::lround(px.x())),
                                              static_cast<int>(std::lround(px.y())));
  ASSERT_EQ(item.kind, Kind::kMesh);
  EXPECT_EQ(picture.scene.mesh_link[item.index], hand().palm_link());
  const Eigen::Vector3i rgb = picture.image.At(static_cast<int>(std::lround(px.x())),
                                               static_cast<int>(std::lround(px.y())));
  EXPECT_GT(rgb.z(), rgb.x());  // blue-ish palm
  // The camera sits on the +x side, outside the bounding sphere of hand and object.
  EXPECT_GT(picture.camera_to_object.translation().x(), 0.3);
}

TEST(GraspRender, DefaultViewShowsTheContactsFromTheSideAndAbove) {
  const GraspImage picture = RenderGrasp(hand(), BoxGrasp(), {.width = 400, .height = 300});
  // The approach is horizontal: the camera is above the box (25 deg elevation) and to its side.
  const Eigen::Vector3d eye = picture.camera_to_object.translation().normalized();
  EXPECT_NEAR(std::asin(eye.z()), 25 * M_PI / 180, 0.1);
  EXPECT_LT(std::abs(eye.dot(Eigen::Vector3d::UnitX())), 0.5);  // from the side of the approach
  int contact_pixels = 0;
  for (int i = 0; i < 3; ++i) contact_pixels += picture.image.CountItem({Kind::kMarker, i});
  EXPECT_GT(contact_pixels, 20);
  EXPECT_GT(picture.image.CountItem({Kind::kMesh, 0}), 5000);  // the box
}

// ---- The grasp file and the tool ----

std::filesystem::path Tool() { return testing::BinaryDir() / "tools" / "capgrasp-render"; }

// Exit status of the tool; its stdout and stderr in *out.
int RunTool(const std::string& args, std::string* out) {
  return testing::RunCommand(Tool().string() + " " + args, out);
}

nlohmann::json GraspJson() {
  const Eigen::Quaterniond q(BoxPalmPose().linear());
  nlohmann::json contacts = nlohmann::json::array();
  for (const GraspContactMark& c : BoxContacts()) {
    contacts.push_back({{"point_m", {c.point.x(), c.point.y(), c.point.z()}},
                        {"normal", {c.normal.x(), c.normal.y(), c.normal.z()}},
                        {"link", "f1_distal"}});
  }
  nlohmann::json grasp = {
      {"rank", 0},
      {"palm_pose",
       {{"translation_m", {0.032, 0, 0}}, {"quaternion_wxyz", {q.w(), q.x(), q.y(), q.z()}}}},
      {"pregrasp_dofs", {0, 0, 0, 0}},
      {"final_dofs", {kFinalDofs[0], kFinalDofs[1], kFinalDofs[2], kFinalDofs[3]}},
      {"contacts", contacts},
      {"state", "not_closed"},
      {"epsilon", 0.0},
      {"volume", 0.0}};
  nlohmann::json second = grasp;
  second["rank"] = 1;
  second["epsilon"] = nullptr;
  return {{"hand", "barrett"},
          {"mesh", "box_cm.off"},
          {"units", "cm"},
          {"scale", 1.0},
          {"mu", 0.5},
          {"grasps", {grasp, second}}};
}

// The box in centimetres beside the grasp file.
std::filesystem::path WriteGraspFile(const std::filesystem::path& dir, const nlohmann::json& j) {
  testing::WriteOff(MakeBox({0.06, 0.06, 0.12}), dir / "box_cm.off", 100.0);
  std::ofstream(dir / "grasps.json") << j.dump(1);
  return dir / "grasps.json";
}

TEST(GraspFile, ReadsTheFormatAndResolvesTheMeshBesideIt) {
  const auto dir = testing::ScratchDir("grasp_file");
  const GraspFile file = ReadGraspFile(WriteGraspFile(dir, GraspJson()), 4);
  EXPECT_EQ(file.hand, "barrett");
  EXPECT_EQ(file.mesh, dir / "box_cm.off");
  EXPECT_EQ(file.units, LengthUnit::kCentimetre);
  ASSERT_EQ(file.grasps.size(), 2u);
  const GraspFileEntry& best = file.Rank(0);
  EXPECT_TRUE(best.palm_pose.isApprox(BoxPalmPose(), 1e-9));
  EXPECT_EQ(best.final_dofs, Eigen::VectorXd(kFinalDofs));
  ASSERT_EQ(best.contacts.size(), 3u);
  EXPECT_EQ(best.contacts[2].link, "f1_distal");
  EXPECT_EQ(best.state, "not_closed");
  EXPECT_FALSE(file.Rank(1).epsilon.has_value());  // null
  EXPECT_THROW(file.Rank(2), Error);
}

struct BadFile {
  std::string label;
  std::function<void(nlohmann::json&)> mutate;
  std::string expected;  // in the message
};

TEST(GraspFile, BadFilesNameTheField) {
  const std::vector<BadFile> cases = {
      {"no grasps", [](nlohmann::json& j) { j.erase("grasps"); }, "grasps.json: grasps: missing"},
      {"dof count",
       [](nlohmann::json& j) {
         j["grasps"][1]["final_dofs"] = {0, 1, 1};
       },
       "grasps[1].final_dofs: 3 values, the hand has 4 DOFs"},
      {"quaternion",
       [](nlohmann::json& j) {
         j["grasps"][0]["palm_pose"]["quaternion_wxyz"] = {1, 1, 0, 0};
       },
       "grasps[0].palm_pose.quaternion_wxyz: not a unit quaternion"},
      {"contact",
       [](nlohmann::json& j) { j["grasps"][0]["contacts"][1].erase("normal"); },
       "grasps[0].contacts[1].normal: missing"},
      {"mesh",
       [](nlohmann::json& j) { j["mesh"] = "nowhere.off"; },
       "mesh: the mesh file 'nowhere.off' does not exist"},
      {"units", [](nlohmann::json& j) { j["units"] = "furlong"; }, "units:"},
  };
  for (const BadFile& c : cases) {
    const auto dir = testing::ScratchDir("bad_grasp_file");
    nlohmann::json j = GraspJson();
    c.mutate(j);
    try {
      ReadGraspFile(WriteGraspFile(dir, j), 4);
      ADD_FAILURE() << c.label << ": accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput) << c.label;
      EXPECT_NE(std::string(e.what()).find(c.expected), std::string::npos)
          << c.label << ": " << e.what();
    }
  }
}

class GraspTool : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(Tool())) GTEST_SKIP() << "capgrasp-render not built at " << Tool();
  }
};

TEST_F(GraspTool, DrawsTheGraspAsAColourPng) {
  const auto dir = testing::ScratchDir("grasp_tool");
  const auto file = WriteGraspFile(dir, GraspJson());
  std::string err;
  ASSERT_EQ(RunTool("grasp --grasps " + file.string() + " --size 400x300 --out " +
                        (dir / "g.png").string(),
                    &err),
            0)
      << err;
  const cv::Mat png = cv::imread((dir / "g.png").string(), cv::IMREAD_COLOR);
  ASSERT_EQ(png.cols, 400);
  ASSERT_EQ(png.rows, 300);
  // The same picture as RenderGrasp draws (the file is the box in cm, read as metres x 0.01).
  const GraspImage expected = RenderGrasp(hand(), BoxGrasp(), {.width = 400, .height = 300});
  cv::Mat diff;
  cv::absdiff(png, expected.image.bgr, diff);
  EXPECT_LT(cv::countNonZero(diff.reshape(1) > 8), 200);  // float rounding of the cm mesh only
  int red = 0;
  for (int v = 0; v < png.rows; ++v) {
    for (int u = 0; u < png.cols; ++u) {
      const cv::Vec3b p = png.at<cv::Vec3b>(v, u);
      red += p[2] > 150 && p[1] < 40 && p[0] < 40;
    }
  }
  EXPECT_GT(red, 20);  // the contacts
  // Rank 1, the pre-grasp, another view: a different picture.
  ASSERT_EQ(RunTool("grasp --grasps " + file.string() +
                        " --rank 1 --pregrasp --view 0,0,1 --size 400x300 --out " +
                        (dir / "p.png").string(),
                    &err),
            0)
      << err;
  EXPECT_GT(cv::norm(cv::imread((dir / "p.png").string()), png, cv::NORM_L1), 1e5);
  // --view alone moves the camera: the same as RenderGrasp from that direction.
  ASSERT_EQ(RunTool("grasp --grasps " + file.string() + " --view 0.2,0.1,1 --size 400x300 --out " +
                        (dir / "v.png").string(),
                    &err),
            0)
      << err;
  const GraspImage top =
      RenderGrasp(hand(),
                  BoxGrasp(),
                  {.width = 400, .height = 300, .view_direction = Eigen::Vector3d(0.2, 0.1, 1)});
  cv::absdiff(cv::imread((dir / "v.png").string()), top.image.bgr, diff);
  EXPECT_LT(cv::countNonZero(diff.reshape(1) > 8), 200);
  EXPECT_GT(cv::norm(top.image.bgr, expected.image.bgr, cv::NORM_L1), 1e5);
}

TEST_F(GraspTool, BadInputExitsOneAndUsageTwo) {
  const auto dir = testing::ScratchDir("grasp_tool_errors");
  std::string err;
  nlohmann::json j = GraspJson();
  j["grasps"][0]["final_dofs"] = {0, 1};
  const auto file = WriteGraspFile(dir, j);
  const std::string out = " --out " + (dir / "x.png").string();
  EXPECT_EQ(RunTool("grasp --grasps " + file.string() + out, &err), 1);
  EXPECT_NE(err.find("grasps[0].final_dofs: 2 values, the hand has 4 DOFs"), std::string::npos)
      << err;
  WriteGraspFile(dir, GraspJson());
  EXPECT_EQ(RunTool("grasp --grasps " + file.string() + " --rank 7" + out, &err), 1);
  EXPECT_NE(err.find("no grasp of rank 7 (ranks: 0, 1)"), std::string::npos) << err;
  testing::WriteBytes(dir / "box_cm.off", "OFF\nnot a mesh\n");
  EXPECT_EQ(RunTool("grasp --grasps " + file.string() + out, &err), 1);
  EXPECT_NE(err.find("box_cm.off"), std::string::npos) << err;
  EXPECT_EQ(RunTool("grasp --grasps " + (dir / "none.json").string() + out, &err), 1);
  EXPECT_NE(err.find("none.json"), std::string::npos) << err;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
  EXPECT_EQ(RunTool("grasp --grasps " + file.string(), &err), 2);  // no --out
  EXPECT_NE(err.find("--out is required"), std::string::npos) << err;
  EXPECT_EQ(RunTool("grasp --grasps " + file.string() + " --size 400" + out, &err), 2);
  EXPECT_EQ(RunTool("grasp --grasps " + file.string() + " --view 0,0,0" + out, &err), 2);
}

// A release holding the box at scales 1 and 2 and the box grasp (rank 0) of the scale-1 instance.
std::filesystem::path WriteRelease(const std::filesystem::path& dir) {
  const Mesh box = MakeBox({0.06, 0.06, 0.12});
  const auto path = dir / "release.db";
  auto release = store::ReleaseStore::OpenForWriting(path);
  release.InitRelease(store::ReleaseParameters{}.ToJson(), "[]");  // grasps.hand: barrett
  store::ModelRecord model;
  model.name = "box";
  model.source_path = "/data/box.off";
  model.stats = ComputeMeshStats(box);
  const std::int64_t id = release.InsertModel(model, box, {1.0, 2.0}, 0);
  PlannedGrasp planned;
  planned.palm_pose = BoxPalmPose();
  planned.pregrasp_dofs = Eigen::VectorXd::Zero(4);
  planned.result.final_dofs = kFinalDofs;
  planned.result.final_joints = hand().JointValues(kFinalDofs);
  planned.result.breakaway_at.assign(4, std::nullopt);
  for (const GraspContactMark& c : BoxContacts()) {
    planned.result.contacts.push_back(
        {.contact = {.point = c.point, .normal = c.normal}, .link = hand().FindLink("f1_distal")});
  }
  planned.result.quality = {.state = ClosureState::kClosed, .epsilon = 0.1, .volume = 0.01};
  store::InsertGrasps(release.db(), id, {{release.Instances(id)[0].instance_id, 0, planned}}, 0.1);
  return path;
}

TEST_F(GraspTool, DrawsAGraspOfARelease) {
  const auto dir = testing::ScratchDir("grasp_tool_db");
  const std::string db = WriteRelease(dir).string();
  std::string err;
  ASSERT_EQ(
      RunTool("grasp --db " + db + " --model box --size 400x300 --out " + (dir / "g.png").string(),
              &err),
      0)
      << err;
  const GraspImage expected = RenderGrasp(hand(), BoxGrasp(), {.width = 400, .height = 300});
  cv::Mat diff;
  cv::absdiff(cv::imread((dir / "g.png").string()), expected.image.bgr, diff);
  EXPECT_LT(cv::countNonZero(diff.reshape(1) > 8), 200);
  const std::string out = " --out " + (dir / "x.png").string();
  EXPECT_EQ(RunTool("grasp --db " + db + " --model box --scale 3" + out, &err), 1);
  EXPECT_NE(err.find("no instance at scale 3 (scales: 1, 2)"), std::string::npos) << err;
  EXPECT_EQ(RunTool("grasp --db " + db + " --model box --scale 2" + out, &err), 1);
  EXPECT_NE(err.find("has no grasp of rank 0 (ranks: none)"), std::string::npos) << err;
  EXPECT_EQ(RunTool("grasp --db " + db + " --model box --rank 4" + out, &err), 1);
  EXPECT_NE(err.find("no grasp of rank 4 (ranks: 0)"), std::string::npos) << err;
  EXPECT_EQ(RunTool("grasp --db " + db + " --model cup" + out, &err), 1);
  EXPECT_NE(err.find("no model named or numbered 'cup'"), std::string::npos) << err;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
  EXPECT_EQ(RunTool("grasp --db " + db + out, &err), 2);  // no --model
  EXPECT_EQ(RunTool("grasp --db " + db + " --model box --grasps g.json" + out, &err), 2);
}

// Surface crossings of a ray from `origin` (odd: the point is inside a closed mesh).
int Crossings(const EmbreeScene& scene, const Eigen::Vector3f& origin) {
  int crossings = 0;
  float tnear = 0;
  for (int k = 0; k < 10000; ++k) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh{};
    rh.ray = {origin.x(),
              origin.y(),
              origin.z(),
              tnear,
              0.0123f,
              0.0371f,
              0.9992f,
              0.0f,
              std::numeric_limits<float>::infinity(),
              0xFFFFFFFFu,
              0,
              0};
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene.get(), &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) break;
    ++crossings;
    tnear = rh.ray.tfar + 1e-5f;
  }
  return crossings;
}

// capgrasp-plan and the renderer read the same file the same way: on the real mug, the hand
// drawn from the file touches the object at every contact (within the auto-grasp's contact
// tolerance plus float rounding) with the link the file names, and no drawn hand vertex is
// inside the object.
TEST(GraspRender, PlannedMugGraspIsDrawnTouchingAtItsContacts) {
  CAPGRASP_REQUIRE_SHARED_DATA("ycb/025_mug/model.obj");
  const auto planner = testing::BinaryDir() / "tools" / "capgrasp-plan";
  if (!std::filesystem::exists(planner)) GTEST_SKIP() << "capgrasp-plan not built at " << planner;
  const auto dir = testing::ScratchDir("planned_mug");
  std::string out;
  ASSERT_EQ(testing::RunCommand(planner.string() + " --mesh " +
                                    (testing::SharedData() / "ycb/025_mug/model.obj").string() +
                                    " --grasps 2 --trials 120 --out " + (dir / "mug.json").string(),
                                &out),
            0)
      << out;
  const GraspFile file = ReadGraspFile(dir / "mug.json", hand().num_dofs());
  ASSERT_FALSE(file.grasps.empty());
  const GraspFileEntry& best = file.Rank(0);
  ASSERT_GE(best.contacts.size(), 3u);
  const Mesh object = LoadMesh(file.mesh);
  const GraspScene g = MakeGraspScene(hand(),
                                      LinkMeshes(hand()),
                                      {.object = std::make_shared<const Mesh>(object),
                                       .palm_pose = best.palm_pose,
                                       .dofs = best.final_dofs,
                                       .breakaway_at = best.breakaway_at,
                                       .joint_values = best.final_joints});
  const EmbreeScene object_scene(object);
  std::vector<MeshCollider> links;
  for (std::size_t m = 1; m < g.scene.meshes.size(); ++m) {
    Mesh posed = *g.scene.meshes[m].mesh;
    posed.Transform(Eigen::Affine3d(g.scene.meshes[m].pose.matrix()));
    int inside = 0;
    for (const Eigen::Vector3f& v : posed.vertices) inside += Crossings(object_scene, v) % 2;
    EXPECT_EQ(inside, 0) << g.scene.meshes[m].name;
    links.emplace_back(posed);
  }
  for (const GraspFileContact& c : best.contacts) {
    Primitive point;
    point.kind = Primitive::Kind::kSphere;
    point.pose = Eigen::Translation3d(c.point) * Eigen::Isometry3d::Identity();
    bool found = false;
    for (std::size_t m = 1; m < g.scene.meshes.size(); ++m) {
      if (g.scene.meshes[m].name != c.link) continue;
      found = true;
      EXPECT_LT(links[m - 1].Closest(std::span<const Primitive>(&point, 1)).distance, 3e-4)
          << c.link << " at " << c.point.transpose();
    }
    EXPECT_TRUE(found) << c.link;
  }
}

}  // namespace
}  // namespace capgrasp
