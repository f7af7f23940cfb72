// Ferrari-Canny L1 epsilon: every known answer of shared/reference/grasp-quality.md, the
// properties it lists, and the capgrasp-quality tool on a good and on malformed inputs.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "capgrasp/grasp/wrench_space.h"
#include "capgrasp/util/error.h"
#include "test_support.h"
#include "wrench_sets.h"

namespace capgrasp {
namespace {

constexpr double kTol = 1e-6;

}  // namespace

// Readable gtest failures (internal linkage, found by argument-dependent lookup).
[[maybe_unused]] static void PrintTo(ClosureState state, std::ostream* os) {
  *os << ClosureStateName(state);
}

namespace {

// The 4 regular-tetrahedron contacts on a sphere of radius r centred at the origin.
std::vector<GraspContact> TetrahedronContacts(double r) {
  const std::array<Eigen::Vector3d, 4> dirs = {Eigen::Vector3d(1, 1, 1),
                                               Eigen::Vector3d(1, -1, -1),
                                               Eigen::Vector3d(-1, 1, -1),
                                               Eigen::Vector3d(-1, -1, 1)};
  std::vector<GraspContact> contacts;
  for (const auto& d : dirs) {
    const Eigen::Vector3d u = d.normalized();
    contacts.push_back({.point = r * u, .normal = -u});
  }
  return contacts;
}

// Contacts at evenly spread directions on a sphere (a well-closed grasp for the properties).
std::vector<GraspContact> SphereContacts(double r, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  std::vector<GraspContact> contacts;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d u = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    contacts.push_back({.point = r * u, .normal = -u});
  }
  return contacts;
}

TEST(WrenchSetTest, UnitCrossPolytope) {
  std::vector<Wrench> w;
  for (int i = 0; i < 6; ++i) {
    w.push_back(Wrench::Unit(i));
    w.push_back(-Wrench::Unit(i));
  }
  const GraspQuality q = EvaluateWrenchSet(w);
  EXPECT_EQ(q.state, ClosureState::kClosed);
  EXPECT_NEAR(q.epsilon, 1.0 / std::sqrt(6.0), kTol);
  EXPECT_NEAR(q.epsilon, 0.4082483, 1e-7);
  EXPECT_NEAR(q.volume, 64.0 / 720.0, 1e-9);  // 2^n / n!
  EXPECT_EQ(q.rank, 6);
  EXPECT_EQ(q.num_facets, 64);
  std::printf("[measured] +-e_i: epsilon = %.9f, volume = %.9f, facets = %d\n",
              q.epsilon,
              q.volume,
              q.num_facets);
}

using testing::RegularSimplex;

TEST(WrenchSetTest, RegularSimplexInradius) {
  const std::vector<Wrench> w = RegularSimplex();
  for (const auto& v : w) ASSERT_NEAR(v.norm(), 1.0, 1e-12);
  const GraspQuality q = EvaluateWrenchSet(w);
  EXPECT_EQ(q.state, ClosureState::kClosed);
  EXPECT_NEAR(q.epsilon, 1.0 / 6.0, kTol);
  // Regular n-simplex with edge a: a^n / n! * sqrt((n + 1) / 2^n); a = sqrt(2 (n + 1) / n).
  const double a = std::sqrt(14.0 / 6.0);
  EXPECT_NEAR(q.volume, std::pow(a, 6) / 720.0 * std::sqrt(7.0 / 64.0), 1e-9);
  EXPECT_EQ(q.num_facets, 7);
  std::printf("[measured] 6-simplex: epsilon = %.9f, volume = %.9f\n", q.epsilon, q.volume);
}

TEST(WrenchSetTest, ShiftedSimplexIsNotClosed) {
  std::vector<Wrench> w = RegularSimplex();
  for (auto& v : w) v(0) += 2.0;  // origin now outside
  const GraspQuality q = EvaluateWrenchSet(w);
  EXPECT_EQ(q.state, ClosureState::kNotClosed);
  EXPECT_EQ(q.epsilon, 0.0);
  EXPECT_GT(q.volume, 0.0);
}

TEST(WrenchSetTest, OriginOnAFacetIsNotClosed) {
  std::vector<Wrench> w = RegularSimplex();
  const double inradius = 1.0 / 6.0;
  // Shift so that the facet opposite vertex 0 passes through the origin.
  const Wrench towards = w[0] / w[0].norm();
  for (auto& v : w) v += inradius * towards;
  const GraspQuality q = EvaluateWrenchSet(w);
  EXPECT_EQ(q.state, ClosureState::kNotClosed);
  EXPECT_EQ(q.epsilon, 0.0);
}

TEST(WrenchSetTest, EmptyAndFlatSets) {
  EXPECT_EQ(EvaluateWrenchSet({}).state, ClosureState::kNoContacts);
  std::vector<Wrench> flat;
  for (int i = 0; i < 5; ++i) {
    flat.push_back(Wrench::Unit(i));
    flat.push_back(-Wrench::Unit(i));
  }
  const GraspQuality q = EvaluateWrenchSet(flat);
  EXPECT_EQ(q.state, ClosureState::kDegenerate);
  EXPECT_EQ(q.rank, 5);
  EXPECT_EQ(q.epsilon, 0.0);
  EXPECT_EQ(q.volume, 0.0);
}

TEST(WrenchSetTest, QhullFailureOnANearlyFlatSetIsReportedNotFatal) {
  // A cross-polytope 1e-14 thin in one direction passes a (too) loose rank tolerance; qhull
  // then reports the set as singular through its error return: the answer is "degenerate",
  // with no crash, no output on stderr and no leak (run under CAPGRASP_SANITIZE to check).
  std::vector<Wrench> w;
  for (int i = 0; i < 6; ++i) {
    const Wrench a = Wrench::Unit(i) * (i == 5 ? 1e-14 : 1.0);
    w.push_back(a);
    w.push_back(-a);
  }
  const GraspQuality q = EvaluateWrenchSet(w, {.rank_tolerance = 1e-15});
  EXPECT_EQ(q.rank, 6);
  EXPECT_EQ(q.state, ClosureState::kDegenerate);
  EXPECT_EQ(q.epsilon, 0.0);
  // 1e-8 thin is a proper (thin) hull with the default tolerance: epsilon is the
  // half-thickness; 1e-10 thin counts as flat by our own rank check, before qhull.
  for (auto& v : w) v(5) *= 1e6;
  const GraspQuality thin = EvaluateWrenchSet(w);
  EXPECT_EQ(thin.state, ClosureState::kClosed);
  EXPECT_NEAR(thin.epsilon, 1e-8, 1e-14);
  for (auto& v : w) v(5) *= 1e-2;
  const GraspQuality flat = EvaluateWrenchSet(w);
  EXPECT_EQ(flat.state, ClosureState::kDegenerate);
  EXPECT_EQ(flat.rank, 5);
}

TEST(WrenchSetTest, NonFiniteWrenchRejected) {
  std::vector<Wrench> w = RegularSimplex();
  w[3](2) = std::nan("");
  EXPECT_THROW(EvaluateWrenchSet(w), Error);
}

class SphereTetrahedronTest : public ::testing::TestWithParam<double> {};

TEST_P(SphereTetrahedronTest, KnownEpsilon) {
  const double r = GetParam();
  const auto contacts = TetrahedronContacts(r);
  const GraspQuality q = EvaluateGrasp(contacts, Eigen::Vector3d::Zero(), r, {.mu = 0.5});
  EXPECT_EQ(q.state, ClosureState::kClosed);
  EXPECT_NEAR(q.epsilon, 0.3430275, 1e-6);
  EXPECT_EQ(q.num_wrenches, 32);
  std::printf(
      "[measured] sphere r = %g, tetrahedral contacts, mu 0.5: epsilon = %.9f, "
      "volume = %.9g\n",
      r,
      q.epsilon,
      q.volume);
}

INSTANTIATE_TEST_SUITE_P(Radii, SphereTetrahedronTest, ::testing::Values(1.0, 50.0, 0.03));

TEST(GraspQualityTest, TwoAntipodalContactsAreDegenerate) {
  const std::vector<GraspContact> contacts = {
      {.point = {1, 0, 0}, .normal = {-1, 0, 0}},
      {.point = {-1, 0, 0}, .normal = {1, 0, 0}},
  };
  const GraspQuality q = EvaluateGrasp(contacts, Eigen::Vector3d::Zero(), 1.0, {.mu = 1.0});
  EXPECT_EQ(q.state, ClosureState::kDegenerate);
  EXPECT_EQ(q.rank, 5);
  EXPECT_EQ(q.epsilon, 0.0);
}

TEST(GraspQualityTest, NoContacts) {
  const GraspQuality q = EvaluateGrasp({}, Eigen::Vector3d::Zero(), 1.0);
  EXPECT_EQ(q.state, ClosureState::kNoContacts);
  EXPECT_EQ(q.epsilon, 0.0);
  EXPECT_EQ(ClosureStateName(q.state), "no_contacts");
}

TEST(GraspQualityTest, FrictionlessTetrahedronDoesNotClose) {
  // Frictionless contacts: only 4 normal forces, which cannot resist torques (4 points span
  // at most 3 dimensions).
  const std::vector<GraspContact> contacts = TetrahedronContacts(1.0);
  const GraspQuality q = EvaluateGrasp(contacts, Eigen::Vector3d::Zero(), 1.0, {.mu = 0.0});
  EXPECT_NE(q.state, ClosureState::kClosed);
  EXPECT_EQ(q.epsilon, 0.0);
}

TEST(GraspQualityTest, ContactsOnOneSideAreNotClosed) {
  // Five contacts on the upper hemisphere, pushing down: full rank but no closure.
  std::vector<GraspContact> contacts;
  for (int i = 0; i < 5; ++i) {
    const double a = 2 * std::numbers::pi * i / 5;
    const Eigen::Vector3d u =
        Eigen::Vector3d(0.5 * std::cos(a), 0.5 * std::sin(a), 0.8).normalized();
    contacts.push_back({.point = u, .normal = -u});
  }
  contacts.push_back({.point = {0, 0, 1}, .normal = {0, 0, -1}});
  const GraspQuality q = EvaluateGrasp(contacts, Eigen::Vector3d::Zero(), 1.0, {.mu = 0.5});
  EXPECT_EQ(q.state, ClosureState::kNotClosed);
  EXPECT_EQ(q.rank, 6);
  EXPECT_EQ(q.epsilon, 0.0);
  EXPECT_GT(q.volume, 0.0);
}

TEST(GraspQualityTest, TangentConventionNearX) {
  // A normal (anti)parallel to x uses n x (0,0,1); the result must still be a proper cone.
  const std::vector<GraspContact> c = {{.point = {1, 0, 0}, .normal = {-1, 0, 0}}};
  const auto w = ContactWrenches(c, Eigen::Vector3d::Zero(), 1.0, {.mu = 0.5});
  ASSERT_EQ(w.size(), 8u);
  for (const auto& v : w) {
    EXPECT_NEAR(v(0), -1.0, 1e-12);
    EXPECT_NEAR(v.segment<2>(1).norm(), 0.5, 1e-12);
  }
}

TEST(GraspQualityTest, InvalidInputsNameTheField) {
  const auto contacts = TetrahedronContacts(1.0);
  auto message = [&](auto&& call) -> std::string {
    try {
      call();
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
      return e.what();
    }
    ADD_FAILURE() << "no exception";
    return "";
  };
  EXPECT_NE(message([&] {
              EvaluateGrasp(contacts, Eigen::Vector3d::Zero(), 1.0, {.mu = -0.1});
            }).find("mu"),
            std::string::npos);
  EXPECT_NE(
      message([&] { EvaluateGrasp(contacts, Eigen::Vector3d::Zero(), 0.0); }).find("torque_radius"),
      std::string::npos);
  EXPECT_NE(message([&] {
              EvaluateGrasp(contacts, Eigen::Vector3d::Zero(), 1.0, {.friction_edges = 2});
            }).find("friction_edges"),
            std::string::npos);
  auto bad = contacts;
  bad[2].normal = Eigen::Vector3d::Zero();
  EXPECT_NE(
      message([&] { EvaluateGrasp(bad, Eigen::Vector3d::Zero(), 1.0); }).find("contacts[2].normal"),
      std::string::npos);
  bad = contacts;
  bad[1].point.x() = std::numeric_limits<double>::infinity();
  EXPECT_NE(
      message([&] { EvaluateGrasp(bad, Eigen::Vector3d::Zero(), 1.0); }).find("contacts[1].point"),
      std::string::npos);
}

// ---- Properties ----

TEST(GraspQualityPropertyTest, RigidMotionInvariance) {
  const auto contacts = SphereContacts(0.04, 6, 7);
  const Eigen::Vector3d com(0.0, 0.0, 0.0);
  auto moved_quality = [&](const Eigen::Isometry3d& motion, int k) {
    std::vector<GraspContact> moved;
    for (const auto& c : contacts)
      moved.push_back({.point = motion * c.point, .normal = motion.linear() * c.normal});
    return EvaluateGrasp(moved, motion * com, 0.04, {.friction_edges = k});
  };
  const GraspQuality base = moved_quality(Eigen::Isometry3d::Identity(), 8);
  ASSERT_EQ(base.state, ClosureState::kClosed);
  // Translations and rotations about x keep every contact's tangent frame (it is built from
  // world x): epsilon and volume are exactly invariant.
  Eigen::Isometry3d about_x = Eigen::Isometry3d::Identity();
  about_x.rotate(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitX()));
  about_x.pretranslate(Eigen::Vector3d(0.3, -2.0, 5.0));
  const GraspQuality q = moved_quality(about_x, 8);
  EXPECT_NEAR(q.epsilon, base.epsilon, 1e-9);
  EXPECT_NEAR(q.volume, base.volume, 1e-9 * base.volume);
  // A general rotation turns each sampled cone polygon about its normal, so with k = 8 epsilon
  // moves by the sampling only (cos(pi/8) = 0.92 between the inscribed and circumscribed
  // cones); with k = 16 (cos(pi/16) = 0.98) the change is smaller.
  const GraspQuality fine = moved_quality(Eigen::Isometry3d::Identity(), 16);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  double worst8 = 0.0;
  double worst16 = 0.0;
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
    motion.rotate(Eigen::Quaterniond(Eigen::Vector4d(u(rng), u(rng), u(rng), u(rng)).normalized()));
    motion.pretranslate(Eigen::Vector3d(u(rng), u(rng), u(rng)));
    const GraspQuality q8 = moved_quality(motion, 8);
    const GraspQuality q16 = moved_quality(motion, 16);
    EXPECT_EQ(q8.state, ClosureState::kClosed);
    worst8 = std::max(worst8, std::abs(q8.epsilon - base.epsilon) / base.epsilon);
    worst16 = std::max(worst16, std::abs(q16.epsilon - fine.epsilon) / fine.epsilon);
  }
  EXPECT_LT(worst8, 0.10);
  EXPECT_LT(worst16, 0.04);
  EXPECT_LT(worst16, worst8);  // finer cones, closer to invariant
  std::printf(
      "[measured] rigid motion: relative epsilon change k=8 %.4f, k=16 %.4f\n", worst8, worst16);
}

TEST(GraspQualityPropertyTest, UniformScaleInvariance) {
  const auto contacts = SphereContacts(1.0, 5, 11);
  const Eigen::Vector3d com(0.1, -0.05, 0.02);
  const GraspQuality base = EvaluateGrasp(contacts, com, 1.2);
  ASSERT_EQ(base.state, ClosureState::kClosed);
  for (double s : {0.001, 0.05, 20.0}) {
    std::vector<GraspContact> scaled;
    for (const auto& c : contacts) scaled.push_back({.point = s * c.point, .normal = c.normal});
    const GraspQuality q = EvaluateGrasp(scaled, s * com, s * 1.2);
    EXPECT_NEAR(q.epsilon, base.epsilon, 1e-9) << "scale " << s;
    EXPECT_NEAR(q.volume, base.volume, 1e-9 * base.volume) << "scale " << s;
  }
}

TEST(GraspQualityPropertyTest, MonotoneInMu) {
  const auto contacts = SphereContacts(1.0, 4, 5);
  double previous = 0.0;
  for (double mu : {0.2, 0.3, 0.5, 0.8, 1.0, 1.5}) {
    const GraspQuality q = EvaluateGrasp(contacts, Eigen::Vector3d::Zero(), 1.0, {.mu = mu});
    EXPECT_GE(q.epsilon, previous - 1e-12) << "mu " << mu;
    previous = q.epsilon;
  }
  EXPECT_GT(previous, 0.0);
}

TEST(GraspQualityPropertyTest, MonotoneInAddedContacts) {
  const auto all = SphereContacts(1.0, 10, 21);
  double previous = 0.0;
  for (std::size_t n = 1; n <= all.size(); ++n) {
    const std::vector<GraspContact> some(all.begin(), all.begin() + static_cast<long>(n));
    const GraspQuality q = EvaluateGrasp(some, Eigen::Vector3d::Zero(), 1.0);
    EXPECT_GE(q.epsilon, previous - 1e-12) << n << " contacts";
    previous = q.epsilon;
  }
  EXPECT_GT(previous, 0.0);
}

TEST(GraspQualityPropertyTest, OrderFree) {
  auto contacts = SphereContacts(1.0, 7, 9);
  const GraspQuality base = EvaluateGrasp(contacts, Eigen::Vector3d::Zero(), 1.0);
  std::mt19937 rng(1);
  for (int trial = 0; trial < 5; ++trial) {
    std::shuffle(contacts.begin(), contacts.end(), rng);
    const GraspQuality q = EvaluateGrasp(contacts, Eigen::Vector3d::Zero(), 1.0);
    EXPECT_EQ(q.state, base.state);
    EXPECT_NEAR(q.epsilon, base.epsilon, 1e-9);
    EXPECT_NEAR(q.volume, base.volume, 1e-9 * base.volume);
  }
}

TEST(GraspQualityPropertyTest, ManyContactsAndRepeatedPointsDoNotBreakQhull) {
  // Duplicate contacts produce duplicate wrenches (coincident points for qhull).
  auto contacts = SphereContacts(1.0, 12, 4);
  const auto copy = contacts;
  contacts.insert(contacts.end(), copy.begin(), copy.end());
  const GraspQuality q =
      EvaluateGrasp(contacts, Eigen::Vector3d::Zero(), 1.0, {.friction_edges = 16});
  EXPECT_EQ(q.state, ClosureState::kClosed);
  const GraspQuality once =
      EvaluateGrasp(copy, Eigen::Vector3d::Zero(), 1.0, {.friction_edges = 16});
  EXPECT_NEAR(q.epsilon, once.epsilon, 1e-9);
}

// ---- The capgrasp-quality tool ----

std::filesystem::path QualityTool() { return testing::BinaryDir() / "tools" / "capgrasp-quality"; }

struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

RunResult RunTool(const std::string& args, const std::string& dir) {
  const std::string out = dir + "/stdout.txt";
  const std::string err = dir + "/stderr.txt";
  const std::string command = QualityTool().string() + " " + args + " >" + out + " 2>" + err;
  RunResult r;
  const int status = std::system(command.c_str());
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  auto slurp = [](const std::string& path) {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

TEST(QualityToolTest, GoodAndMalformedInputs) {
  if (!std::filesystem::exists(QualityTool()))
    GTEST_SKIP() << "capgrasp-quality not built at " << QualityTool();
  const auto dir = testing::ScratchDir("tool");
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return (dir / name).string();
  };
  // The sphere of radius 50 with the 4 tetrahedral contacts (1/sqrt(3) * 50 = 28.8675...).
  const double s = 50.0 / std::sqrt(3.0);
  char good[1024];
  std::snprintf(good,
                sizeof good,
                R"({"mu": 0.5, "center_of_mass": [0, 0, 0], "torque_radius": 50,
                    "contacts": [
                      {"point": [%.17g, %.17g, %.17g], "normal": [-1, -1, -1]},
                      {"point": [%.17g, %.17g, %.17g], "normal": [-1, 1, 1]},
                      {"point": [%.17g, %.17g, %.17g], "normal": [1, -1, 1]},
                      {"point": [%.17g, %.17g, %.17g], "normal": [1, 1, -1]}]})",
                s,
                s,
                s,
                s,
                -s,
                -s,
                -s,
                s,
                -s,
                -s,
                -s,
                s);
  const std::string good_file = write("good.json", good);
  const RunResult ok = RunTool(good_file, dir.string());
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_NE(ok.out.find("\"state\":\"closed\""), std::string::npos) << ok.out;
  const auto pos = ok.out.find("\"epsilon\":");
  ASSERT_NE(pos, std::string::npos) << ok.out;
  EXPECT_NEAR(std::stod(ok.out.substr(pos + 10)), 0.3430275, 1e-6) << ok.out;
  // Same input through stdin.
  const RunResult piped = RunTool("< " + good_file, dir.string());
  EXPECT_EQ(piped.exit_code, 0) << piped.err;
  EXPECT_EQ(piped.out, ok.out);

  struct Bad {
    std::string json;
    std::string field;  // what the error must name
  };
  const std::vector<Bad> bad = {
      {R"({"mu": 0.5, "center_of_mass": [0,0,0], "torque_radius": 1, "contacts": [)", "JSON"},
      {R"({"center_of_mass": [0,0,0], "torque_radius": 1, "contacts": []})", "mu"},
      {R"({"mu": -1, "center_of_mass": [0,0,0], "torque_radius": 1, "contacts": []})", "mu"},
      {R"({"mu": 0.5, "center_of_mass": [0,0], "torque_radius": 1, "contacts": []})",
       "center_of_mass"},
      {R"({"mu": 0.5, "center_of_mass": [0,0,0], "torque_radius": 0, "contacts": []})",
       "torque_radius"},
      {R"({"mu": 0.5, "center_of_mass": [0,0,0], "torque_radius": 1, "contacts": {}})", "contacts"},
      {R"({"mu": 0.5, "center_of_mass": [0,0,0], "torque_radius": 1,
           "contacts": [{"point": [1,0,0], "normal": [0,0,0]}]})",
       "contacts[0].normal"},
      {R"({"mu": 0.5, "center_of_mass": [0,0,0], "torque_radius": 1,
           "contacts": [{"point": [1,"x",0], "normal": [1,0,0]}]})",
       "contacts[0].point"},
      {R"({"mu": 0.5, "center_of_mass": [0,0,1e999], "torque_radius": 1, "contacts": []})",
       "center_of_mass"},
      {R"({"mu": 0.5, "center_of_mass": [0,0,0], "torque_radius": 1, "contacts": [],
           "friction_edges": 2.5})",
       "friction_edges"},
  };
  for (std::size_t i = 0; i < bad.size(); ++i) {
    const std::string file = write("bad" + std::to_string(i) + ".json", bad[i].json);
    const RunResult r = RunTool(file, dir.string());
    EXPECT_NE(r.exit_code, 0) << bad[i].json;
    EXPECT_NE(r.err.find(bad[i].field), std::string::npos)
        << "stderr should name '" << bad[i].field << "': " << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
  const RunResult missing = RunTool((dir / "no-such-file.json").string(), dir.string());
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE(missing.err.find("no-such-file.json"), std::string::npos) << missing.err;

  const RunResult help = RunTool("--help", dir.string());
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("torque_radius"), std::string::npos);
}

}  // namespace
}  // namespace capgrasp
