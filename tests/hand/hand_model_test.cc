// HandModel: the two shipped hands, forward kinematics with known answers, couplings, limits,
// breakaway, eigengrasps, and malformed descriptions rejected with the field named.
#include "capgrasp/hand/hand_model.h"

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>

#include "capgrasp/util/error.h"
#include "test_support.h"

namespace capgrasp {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kMm = 1e-3;

Eigen::VectorXd Dofs(std::initializer_list<double> values) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (double x : values) v(i++) = x;
  return v;
}

Eigen::Vector3d TipOf(const HandModel& hand, const Eigen::VectorXd& dofs, std::string_view link) {
  const auto poses = hand.ForwardKinematics(dofs);
  const int index = hand.FindLink(link);
  EXPECT_GE(index, 0) << link;
  return poses[index] * *hand.links()[index].fingertip;
}

class BarrettTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { hand_ = new HandModel(LoadHand("barrett")); }
  static void TearDownTestSuite() {
    delete hand_;
    hand_ = nullptr;
  }
  static const HandModel& hand() { return *hand_; }

 private:
  static inline HandModel* hand_ = nullptr;
};

TEST_F(BarrettTest, Structure) {
  EXPECT_EQ(hand().name(), "barrett_bh8");
  EXPECT_EQ(hand().num_dofs(), 4);
  EXPECT_EQ(hand().joints().size(), 8u);
  EXPECT_EQ(hand().links().size(), 9u);
  EXPECT_EQ(hand().palm_link(), 0);
  EXPECT_EQ(hand().links()[0].name, "palm");
  EXPECT_TRUE(hand().approach().direction.isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_DOUBLE_EQ(hand().friction().mu, 0.5);
  const auto& spread = hand().dofs()[0];
  EXPECT_EQ(spread.name, "spread");
  EXPECT_FALSE(spread.closes);
  EXPECT_NEAR(spread.max, std::numbers::pi, 1e-12);
  EXPECT_DOUBLE_EQ(spread.max_effort, 50.0);
  for (int d = 1; d <= 3; ++d) {
    EXPECT_TRUE(hand().dofs()[d].closes);
    EXPECT_NEAR(hand().dofs()[d].max, 144 * kDeg, 1e-12);
    ASSERT_TRUE(hand().dofs()[d].breakaway.has_value());
    EXPECT_DOUBLE_EQ(hand().dofs()[d].breakaway->torque, 0.5);
  }
  EXPECT_DOUBLE_EQ(hand().dofs()[1].max_effort, 2.5);
  EXPECT_DOUBLE_EQ(hand().dofs()[3].max_effort, 5.0);
  double mass = 0.0;
  for (const auto& link : hand().links()) {
    mass += link.mass;
    EXPECT_FALSE(link.collision.empty()) << link.name;
  }
  EXPECT_NEAR(mass, 1.0 + 2 * 0.2 + 6 * 0.1, 1e-12);
}

TEST_F(BarrettTest, ZeroPoseFingertipsByHand) {
  // At zero DOFs every finger lies open: the proximal link tilted 5 deg and the distal 45 deg
  // towards +z, fingers 1 and 2 along +y from knuckles at (+-25, 50, -1), the thumb along -y
  // from its base at (0, -50, -1). Tip = knuckle + 70 (cos 5, sin 5) + 55 (cos 45, sin 45).
  const double along = 70 * std::cos(5 * kDeg) + 55 * std::cos(45 * kDeg);  // 158.6245 - 50
  const double up = 70 * std::sin(5 * kDeg) + 55 * std::sin(45 * kDeg);     // 44.9918
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(4);
  const Eigen::Vector3d f1 = TipOf(hand(), zero, "f1_distal") / kMm;
  const Eigen::Vector3d f2 = TipOf(hand(), zero, "f2_distal") / kMm;
  const Eigen::Vector3d f3 = TipOf(hand(), zero, "f3_distal") / kMm;
  EXPECT_TRUE(f1.isApprox(Eigen::Vector3d(25, 50 + along, -1 + up), 1e-9)) << f1.transpose();
  EXPECT_TRUE(f2.isApprox(Eigen::Vector3d(-25, 50 + along, -1 + up), 1e-9)) << f2.transpose();
  EXPECT_TRUE(f3.isApprox(Eigen::Vector3d(0, -50 - along, -1 + up), 1e-9)) << f3.transpose();
  EXPECT_NEAR(f1.y(), 158.6245, 1e-4);
  EXPECT_NEAR(f1.z(), 43.9918, 1e-4);
  const auto tips = hand().Fingertips(hand().ForwardKinematics(zero));
  EXPECT_EQ(tips.size(), 3u);
}

TEST_F(BarrettTest, FlexFollowsTheCouplings) {
  for (double d_deg : {0.0, 20.0, 60.0, 90.0, 144.0}) {
    const double d = d_deg * kDeg;
    const Eigen::VectorXd dofs = Dofs({0, d, d, d});
    const Eigen::VectorXd q = hand().JointValues(dofs);
    EXPECT_NEAR(q(hand().FindJoint("f1_proximal")), d + 5 * kDeg, 1e-12);
    EXPECT_NEAR(q(hand().FindJoint("f1_distal")), d / 3 + 40 * kDeg, 1e-12);
    EXPECT_NEAR(q(hand().FindJoint("f3_distal")), d / 3 + 40 * kDeg, 1e-12);
    // In the finger's plane (x = -25 for finger 2): angles add up along the chain.
    const double a1 = 5 * kDeg + d;
    const double a2 = a1 + 40 * kDeg + d / 3;
    const Eigen::Vector3d expected(-25,
                                   50 + 70 * std::cos(a1) + 55 * std::cos(a2),
                                   -1 + 70 * std::sin(a1) + 55 * std::sin(a2));
    const Eigen::Vector3d tip = TipOf(hand(), dofs, "f2_distal") / kMm;
    EXPECT_LT((tip - expected).norm(), 1e-9) << d_deg << " deg: " << tip.transpose();
    // The thumb mirrors finger 2 through the plane y = 0 (shifted to x = 0).
    const Eigen::Vector3d thumb = TipOf(hand(), dofs, "f3_distal") / kMm;
    EXPECT_LT((thumb - Eigen::Vector3d(0, -expected.y(), expected.z())).norm(), 1e-9);
  }
}

TEST_F(BarrettTest, SpreadTurnsFingersOneAndTwoOppositeWays) {
  for (double s_deg : {0.0, 30.0, 90.0, 180.0}) {
    const double s = s_deg * kDeg;
    const auto poses = hand().ForwardKinematics(Dofs({s, 0, 0, 0}));
    const Eigen::Vector3d k1 = poses[hand().FindLink("f1_knuckle")].translation() / kMm;
    const Eigen::Vector3d k2 = poses[hand().FindLink("f2_knuckle")].translation() / kMm;
    EXPECT_LT((k1 - Eigen::Vector3d(25 + 50 * std::sin(s), 50 * std::cos(s), -1)).norm(), 1e-9)
        << s_deg;
    EXPECT_LT((k2 - Eigen::Vector3d(-25 - 50 * std::sin(s), 50 * std::cos(s), -1)).norm(), 1e-9)
        << s_deg;
  }
}

TEST_F(BarrettTest, JointAxes) {
  const Eigen::VectorXd q = hand().JointValues(Eigen::VectorXd::Zero(4));
  const auto axes = hand().JointAxes(q);
  // Spread axes are palm z (finger 1's frame is turned over: -z), flex axes palm x through the
  // knuckles at zero spread, the thumb's flex axis -x through (0, -50, -1).
  const auto& s1 = axes[hand().FindJoint("f1_spread")];
  EXPECT_TRUE(s1.direction.isApprox(-Eigen::Vector3d::UnitZ(), 1e-12));
  EXPECT_TRUE((s1.point / kMm).isApprox(Eigen::Vector3d(25, 0, -1), 1e-12));
  const auto& p2 = axes[hand().FindJoint("f2_proximal")];
  EXPECT_TRUE(p2.direction.isApprox(Eigen::Vector3d::UnitX(), 1e-12));
  EXPECT_TRUE((p2.point / kMm).isApprox(Eigen::Vector3d(-25, 50, -1), 1e-12));
  const auto& t = axes[hand().FindJoint("f3_proximal")];
  EXPECT_TRUE(t.direction.isApprox(-Eigen::Vector3d::UnitX(), 1e-12));
  EXPECT_TRUE((t.point / kMm).isApprox(Eigen::Vector3d(0, -50, -1), 1e-12));
}

TEST_F(BarrettTest, LimitsAreChecked) {
  EXPECT_NO_THROW(hand().ForwardKinematics(hand().DofMax()));
  EXPECT_NO_THROW(hand().ForwardKinematics(hand().DofMin()));
  try {
    hand().ForwardKinematics(Dofs({0, 150 * kDeg, 0, 0}));
    ADD_FAILURE() << "no exception";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("f1_flex"), std::string::npos) << e.what();
  }
  EXPECT_THROW(hand().ForwardKinematics(Dofs({-0.01, 0, 0, 0})), Error);
  EXPECT_THROW(hand().ForwardKinematics(Dofs({0, 0, 0})), Error);
  EXPECT_THROW(hand().ForwardKinematics(Dofs({0, std::nan(""), 0, 0})), Error);
  const Eigen::VectorXd clamped = hand().ClampDofs(Dofs({-1, 3, 0.5, 10}));
  EXPECT_TRUE(clamped.isApprox(Dofs({0, 144 * kDeg, 0.5, 144 * kDeg})));
}

TEST_F(BarrettTest, BreakawayKeepsOnlyTheDistalJointMoving) {
  const Eigen::VectorXd dofs = Dofs({0.3, 90 * kDeg, 90 * kDeg, 90 * kDeg});
  std::vector<std::optional<double>> stopped(4);
  stopped[1] = 30 * kDeg;  // finger 1's proximal link stopped when its DOF was at 30 deg
  stopped[0] = 0.3;        // spread has no breakaway: a stopped spread holds every joint
  const Eigen::VectorXd q = hand().JointValues(dofs, stopped);
  EXPECT_NEAR(q(hand().FindJoint("f1_proximal")), 35 * kDeg, 1e-12);
  EXPECT_NEAR(q(hand().FindJoint("f1_distal")), 30 * kDeg + 40 * kDeg, 1e-12);
  EXPECT_NEAR(q(hand().FindJoint("f2_proximal")), 95 * kDeg, 1e-12);  // not stopped
  EXPECT_NEAR(q(hand().FindJoint("f1_spread")), 0.3, 1e-12);
  // Without breakaway set the couplings hold as usual.
  const Eigen::VectorXd plain = hand().JointValues(dofs);
  EXPECT_NEAR(plain(hand().FindJoint("f1_proximal")), 95 * kDeg, 1e-12);
  EXPECT_THROW(hand().JointValues(dofs, std::vector<std::optional<double>>(3)), Error);
}

TEST_F(BarrettTest, Eigengrasps) {
  ASSERT_TRUE(hand().eigengrasps().has_value());
  EXPECT_EQ(hand().eigengrasps()->directions.size(), 2u);
  const Eigen::VectorXd origin = hand().DofsFromEigengrasp(Eigen::VectorXd::Zero(2));
  EXPECT_TRUE(origin.isApprox(Dofs({1.13, 0.79, 0.79, 0.79})));
  const Eigen::VectorXd dofs = hand().DofsFromEigengrasp(Dofs({0.2, -0.3}));
  EXPECT_TRUE(dofs.isApprox(Dofs({1.33, 0.49, 0.49, 0.49})));
  EXPECT_TRUE(hand().EigengraspAmplitudes(dofs).isApprox(Dofs({0.2, -0.3})));
  EXPECT_THROW(hand().DofsFromEigengrasp(Dofs({1, 2, 3})), Error);
}

TEST(ParallelJawTest, StrokeIs85Millimetres) {
  const HandModel jaw = LoadHand("parallel_jaw");
  EXPECT_EQ(jaw.num_dofs(), 1);
  EXPECT_EQ(jaw.dofs()[0].type, JointType::kPrismatic);
  EXPECT_FALSE(jaw.eigengrasps().has_value());
  EXPECT_DOUBLE_EQ(jaw.friction().mu, 1.0);
  const int f1 = jaw.FindLink("finger_1");
  const int f2 = jaw.FindLink("finger_2");
  // The gap between the pads' inner faces, from the collision geometry in the palm frame.
  auto gap = [&](double close) {
    const auto poses = jaw.ForwardKinematics(Dofs({close}));
    auto pad = [&](int link) {
      for (const auto& s : jaw.links()[link].collision)
        if (s.name == "pad") {
          Eigen::AlignedBox3d box;
          const Eigen::AlignedBox3d local = s.BoundsInLink();
          for (int c = 0; c < 8; ++c)
            box.extend(poses[link] * local.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c)));
          return box;
        }
      ADD_FAILURE() << "no pad";
      return Eigen::AlignedBox3d();
    };
    return pad(f1).min().x() - pad(f2).max().x();
  };
  EXPECT_NEAR(gap(jaw.dofs()[0].min) / kMm, 85.0, 1e-9);
  EXPECT_NEAR(gap(jaw.dofs()[0].max) / kMm, 0.0, 1e-9);
  EXPECT_NEAR((gap(jaw.dofs()[0].min) - gap(jaw.dofs()[0].max)) / kMm, 85.0, 1e-9);
  EXPECT_NEAR(gap(0.040) / kMm, 45.0, 1e-9);
  // Fingers move symmetrically, tips 55 mm above the palm face.
  const auto poses = jaw.ForwardKinematics(Dofs({0.020}));
  const auto tips = jaw.Fingertips(poses);
  ASSERT_EQ(tips.size(), 2u);
  EXPECT_TRUE((tips[0].second / kMm).isApprox(Eigen::Vector3d(32.5, 0, 55), 1e-12));
  EXPECT_TRUE((tips[1].second / kMm).isApprox(Eigen::Vector3d(-32.5, 0, 55), 1e-12));
  EXPECT_THROW(jaw.ForwardKinematics(Dofs({0.086})), Error);
}

// ---- Malformed descriptions ----

// A small valid hand: a palm and one revolute finger of two DH links plus one axis link.
nlohmann::json MinimalHand() {
  return nlohmann::json::parse(R"({
    "format": "capgrasp-hand/1",
    "name": "tiny",
    "palm": {"link": "palm", "approach_direction": [0, 0, 2]},
    "friction": {"material": "plastic", "mu": 0.5},
    "dofs": [
      {"name": "flex", "type": "revolute", "min_deg": 0, "max_deg": 90, "max_torque_nm": 1,
       "breakaway": {"joints": ["distal"], "torque_nm": 0.2}},
      {"name": "slide", "type": "prismatic", "min_mm": 0, "max_mm": 10, "max_force_n": 5}
    ],
    "links": [
      {"name": "palm", "mass_kg": 1,
       "collision": [{"type": "box", "size_mm": [10, 20, 30]}]},
      {"name": "proximal", "mass_kg": 0.1,
       "collision": [{"type": "capsule", "radius_mm": 5, "length_mm": 20,
                      "pose": {"translation_mm": [-10, 0, 0],
                               "rotations": [{"axis": "y", "angle_deg": 90}]}}]},
      {"name": "distal", "mass_kg": 0.1, "fingertip_mm": [0, 0, 0],
       "collision": [{"type": "sphere", "radius_mm": 4, "pose": {"translation_mm": [-5, 0, 0]}}]},
      {"name": "slider", "mass_kg": 0.1}
    ],
    "joints": [
      {"name": "proximal", "type": "revolute", "parent": "palm", "child": "proximal",
       "origin": {"translation_mm": [0, 0, 10]},
       "dh": {"theta_deg": 0, "d_mm": 0, "a_mm": 20, "alpha_deg": 0},
       "coupling": {"dof": "flex", "ratio": 1}},
      {"name": "distal", "type": "revolute", "parent": "proximal", "child": "distal",
       "dh": {"theta_deg": 0, "d_mm": 0, "a_mm": 10, "alpha_deg": 0},
       "coupling": {"dof": 0, "ratio": 0.5, "offset_deg": 10},
       "limits": {"min_deg": 0, "max_deg": 60}},
      {"name": "slide", "type": "prismatic", "parent": "palm", "child": "slider",
       "axis": [1, 0, 0], "coupling": {"dof": "slide"}}
    ]
  })");
}

HandModel ParseHand(const nlohmann::json& j) {
  return HandModel::Parse(j.dump(), "tiny.json", std::filesystem::temp_directory_path());
}

TEST(HandModelParseTest, MinimalHandParses) {
  const HandModel hand = ParseHand(MinimalHand());
  EXPECT_EQ(hand.links().size(), 4u);
  EXPECT_TRUE(hand.approach().direction.isApprox(Eigen::Vector3d::UnitZ()));
  // Flex 90 deg: proximal along +y (20 mm), distal at 90 + 55 deg.
  const auto poses = hand.ForwardKinematics(Dofs({90 * kDeg, 0.004}));
  const Eigen::Vector3d tip = poses[2].translation() / kMm;
  EXPECT_TRUE(tip.isApprox(
      Eigen::Vector3d(10 * std::cos(145 * kDeg), 20 + 10 * std::sin(145 * kDeg), 10), 1e-12))
      << tip.transpose();
  EXPECT_TRUE((poses[3].translation() / kMm).isApprox(Eigen::Vector3d(4, 0, 0), 1e-12));
  // Shape bounds: the capsule lies along the proximal link's x, the sphere at the tip.
  const Eigen::AlignedBox3d capsule = hand.links()[1].collision[0].BoundsInLink();
  EXPECT_TRUE((capsule.min() / kMm).isApprox(Eigen::Vector3d(-25, -5, -5), 1e-12));
  EXPECT_TRUE((capsule.max() / kMm).isApprox(Eigen::Vector3d(5, 5, 5), 1e-12));
  const Eigen::AlignedBox3d sphere = hand.links()[2].collision[0].BoundsInLink();
  EXPECT_TRUE((sphere.min() / kMm).isApprox(Eigen::Vector3d(-9, -4, -4), 1e-12));
  const Eigen::AlignedBox3d box = hand.links()[0].collision[0].BoundsInLink();
  EXPECT_TRUE((box.sizes() / kMm).isApprox(Eigen::Vector3d(10, 20, 30), 1e-12));
}

TEST(HandModelParseTest, MeshShapeResolvesAgainstTheHandFile) {
  const auto dir = testing::ScratchDir("mesh");
  std::ofstream(dir / "finger.stl") << "solid x\nendsolid x\n";
  nlohmann::json j = MinimalHand();
  j["links"][3]["collision"] =
      nlohmann::json::parse(R"([{"type": "mesh", "file": "finger.stl", "units": "mm"}])");
  std::ofstream(dir / "tiny.json") << j.dump();
  const HandModel hand = HandModel::Load(dir / "tiny.json");
  const auto& shape = hand.links()[3].collision[0];
  EXPECT_EQ(shape.kind, CollisionShape::Kind::kMesh);
  EXPECT_EQ(shape.mesh_file, std::filesystem::absolute(dir / "finger.stl").lexically_normal());
  EXPECT_EQ(shape.mesh_units, LengthUnit::kMillimetre);
  EXPECT_TRUE(shape.BoundsInLink().isEmpty());
}

struct BadCase {
  std::string label;
  std::function<void(nlohmann::json&)> mutate;
  std::string expected;  // substring of the message: the field path and the problem
};

class MalformedHandTest : public ::testing::TestWithParam<BadCase> {};

TEST_P(MalformedHandTest, RejectedNamingTheField) {
  nlohmann::json j = MinimalHand();
  GetParam().mutate(j);
  try {
    ParseHand(j);
    FAIL() << GetParam().label << ": accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
    const std::string message = e.what();
    EXPECT_EQ(message.rfind("tiny.json: ", 0), 0u) << message;
    EXPECT_NE(message.find(GetParam().expected), std::string::npos)
        << GetParam().label << ": expected '" << GetParam().expected << "' in: " << message;
  }
}

using J = nlohmann::json;
INSTANTIATE_TEST_SUITE_P(
    Cases,
    MalformedHandTest,
    ::testing::Values(
        BadCase{"wrong format", [](J& j) { j["format"] = "graspit"; }, "format: expected"},
        BadCase{"missing name", [](J& j) { j.erase("name"); }, "missing field 'name'"},
        BadCase{"unknown top-level field", [](J& j) { j["hands"] = 1; }, "hands: unknown field"},
        BadCase{"dh a missing",
                [](J& j) { j["joints"][0]["dh"].erase("a_mm"); },
                "joints[0] (proximal).dh: missing a_m or a_mm"},
        BadCase{"unit missing from the name",
                [](J& j) {
                  j["joints"][0]["dh"].erase("a_mm");
                  j["joints"][0]["dh"]["a"] = 20;
                },
                "joints[0] (proximal).dh.a: the unit is part of the name"},
        BadCase{"both units",
                [](J& j) { j["joints"][0]["dh"]["a_m"] = 0.02; },
                "give only one of a_m and a_mm"},
        BadCase{"typo",
                [](J& j) { j["joints"][1]["dh"]["alpha_dge"] = 0; },
                "alpha_dge: unknown field"},
        BadCase{"theta not a number",
                [](J& j) { j["joints"][0]["dh"]["theta_deg"] = "90"; },
                "joints[0] (proximal).dh.theta_deg: expected a number"},
        BadCase{"dh and axis",
                [](J& j) {
                  j["joints"][0]["axis"] = {0, 0, 1};
                },
                "joints[0] (proximal): give exactly one of 'dh'"},
        BadCase{"zero axis",
                [](J& j) {
                  j["joints"][2]["axis"] = {0, 0, 0};
                },
                "joints[2] (slide).axis: must be a non-zero vector"},
        BadCase{"unknown dof",
                [](J& j) { j["joints"][0]["coupling"]["dof"] = "bend"; },
                "joints[0] (proximal).coupling.dof: no DOF named 'bend'"},
        BadCase{"dof index out of range",
                [](J& j) { j["joints"][0]["coupling"]["dof"] = 7; },
                "coupling.dof: index 7 out of range"},
        BadCase{"joint and dof types differ",
                [](J& j) { j["joints"][2]["coupling"]["dof"] = "flex"; },
                "joints[2] (slide).coupling.dof: a prismatic joint cannot follow the revolute DOF"},
        BadCase{"zero ratio",
                [](J& j) { j["joints"][0]["coupling"]["ratio"] = 0; },
                "coupling.ratio: must be non-zero"},
        BadCase{"unknown parent",
                [](J& j) { j["joints"][1]["parent"] = "wrist"; },
                "joints[1] (distal).parent: no link named 'wrist'"},
        BadCase{"parents listed after children",
                [](J& j) { std::swap(j["joints"][0], j["joints"][1]); },
                "joints[0] (distal).parent: link 'proximal' is not the palm"},
        BadCase{"two parents",
                [](J& j) { j["joints"][2]["child"] = "distal"; },
                "joints[2] (slide).child: link 'distal' is already the child"},
        BadCase{"palm as a child",
                [](J& j) { j["joints"][1]["child"] = "palm"; },
                "joints[1] (distal).child: the palm (links[0]) is the root"},
        BadCase{"orphan link",
                [](J& j) { j["links"].push_back(J::parse(R"({"name": "spare", "mass_kg": 0})")); },
                "links[4] (spare): not the child of any joint"},
        BadCase{"palm not first",
                [](J& j) { j["palm"]["link"] = "proximal"; },
                "palm.link: the palm must be links[0]"},
        BadCase{"dof limits reversed",
                [](J& j) { j["dofs"][0]["min_deg"] = 100; },
                "dofs[0] (flex): limits must satisfy min < max"},
        BadCase{"torque on a prismatic dof",
                [](J& j) {
                  j["dofs"][1].erase("max_force_n");
                  j["dofs"][1]["max_torque_nm"] = 1;
                },
                "dofs[1] (slide): missing max_force_n"},
        BadCase{"dof drives nothing",
                [](J& j) {
                  j["dofs"].push_back(J::parse(R"({"name": "idle", "type": "revolute",
                      "min_deg": 0, "max_deg": 1, "max_torque_nm": 1})"));
                },
                "dofs[2] (idle): drives no joint"},
        BadCase{"duplicate link",
                [](J& j) { j["links"][2]["name"] = "proximal"; },
                "links[2].name: duplicate link name 'proximal'"},
        BadCase{"negative mass",
                [](J& j) { j["links"][1]["mass_kg"] = -1; },
                "links[1] (proximal).mass_kg: must be >= 0"},
        BadCase{"bad box",
                [](J& j) {
                  j["links"][0]["collision"][0]["size_mm"] = {10, 0, 30};
                },
                "links[0] (palm).collision[0].size: all three sides must be > 0"},
        BadCase{"bad shape type",
                [](J& j) { j["links"][0]["collision"][0]["type"] = "cylinder"; },
                "links[0] (palm).collision[0].type: expected \"box\""},
        BadCase{"missing mesh file",
                [](J& j) {
                  j["links"][3]["collision"] =
                      J::parse(R"([{"type": "mesh", "file": "no/such.stl", "units": "mm"}])");
                },
                "links[3] (slider).collision[0].file: no such file"},
        BadCase{"rotation axis",
                [](J& j) {
                  j["joints"][0]["origin"]["rotations"] =
                      J::parse(R"([{"axis": "w", "angle_deg": 1}])");
                },
                "joints[0] (proximal).origin.rotations[0].axis: expected \"x\""},
        BadCase{"breakaway joint of another dof",
                [](J& j) { j["dofs"][0]["breakaway"]["joints"] = {"slide"}; },
                "dofs[0] (flex).breakaway.joints[0]: joint 'slide' is not coupled to DOF 'flex'"},
        BadCase{"breakaway of every joint",
                [](J& j) {
                  j["dofs"][0]["breakaway"]["joints"] = {"proximal", "distal"};
                },
                "dofs[0] (flex).breakaway.joints: must leave at least one"},
        BadCase{"joint limits tighter than the dof",
                [](J& j) { j["joints"][1]["limits"]["max_deg"] = 50; },
                "joints[1] (distal).limits: DOF 'flex' at its limit"},
        BadCase{"eigengrasp size",
                [](J& j) {
                  j["eigengrasps"] = J::parse(R"({"origin_si": [0.1], "directions": [[1, 0]]})");
                },
                "eigengrasps.origin_si: expected an array of 2 numbers"},
        BadCase{"eigengrasp origin outside the limits",
                [](J& j) {
                  j["eigengrasps"] = J::parse(R"({"origin_si": [3, 0], "directions": [[1, 0]]})");
                },
                "eigengrasps.origin_si[0]: outside the limits of DOF 'flex'"},
        BadCase{
            "negative mu", [](J& j) { j["friction"]["mu"] = -0.1; }, "friction.mu: must be >= 0"},
        BadCase{"zero approach",
                [](J& j) {
                  j["palm"]["approach_direction"] = {0, 0, 0};
                },
                "palm.approach_direction: must be a non-zero vector"},
        BadCase{"not an object", [](J& j) { j = J::array(); }, "(top level): expected an object"}),
    [](const ::testing::TestParamInfo<BadCase>& info) {
      std::string name;
      for (char c : info.param.label) name += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
      return name;
    });

TEST(HandModelParseTest, MalformedJsonText) {
  try {
    HandModel::Parse("{\"format\": ", "broken.json", ".");
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("broken.json: (top level): malformed JSON"),
              std::string::npos)
        << e.what();
  }
}

TEST(HandModelParseTest, MissingFileIsAnIoError) {
  try {
    HandModel::Load("/nonexistent/hand.json");
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kIo);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/hand.json"), std::string::npos);
  }
}

TEST(HandsDirTest, EnvironmentOverride) {
  const std::filesystem::path source = HandsDir();
  EXPECT_TRUE(std::filesystem::exists(source / "barrett.json")) << source;
  const auto dir = testing::ScratchDir("hands");
  nlohmann::json j = MinimalHand();
  std::ofstream(dir / "tiny.json") << j.dump();
  ::setenv("CAPGRASP_HANDS_DIR", dir.c_str(), 1);
  EXPECT_EQ(HandsDir(), dir);
  EXPECT_EQ(LoadHand("tiny").name(), "tiny");
  ::setenv("CAPGRASP_HANDS_DIR", (dir / "missing").c_str(), 1);
  EXPECT_THROW(HandsDir(), Error);
  ::unsetenv("CAPGRASP_HANDS_DIR");
  EXPECT_EQ(HandsDir(), source);
}

}  // namespace
}  // namespace capgrasp
