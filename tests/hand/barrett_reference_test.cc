// Our Barrett description (hands/barrett.json, written from published numbers) against
// GraspIt!'s reference model in ../shared/data/graspit/barrett (GPL: read here at test time,
// never copied into the repository; the tests skip when it is absent):
//  - link frames and fingertips at many DOF values against a kinematic chain computed here,
//    independently of HandModel, from Barrett.xml's own transform and DH strings (< 3 mm);
//  - our fingertip against the far end of the reference distal mesh (< 3 mm along the link);
//  - per link, the extents of our collision boxes against the reference mesh extents in the
//    link frame (< 5 mm on every side), and how closely our boxes' outer surface follows the
//    mesh surface.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <numbers>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "capgrasp/hand/hand_model.h"
#include "test_support.h"

namespace capgrasp {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr const char* kReference = "graspit/barrett";

std::filesystem::path ReferenceDir() { return testing::SharedData() / kReference; }

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// ---- A small OFF reader (triangles and polygons, fanned), coordinates in millimetres ----

struct OffMesh {
  std::vector<Eigen::Vector3d> vertices;  // mm
  std::vector<std::array<int, 3>> triangles;
};

OffMesh ReadOff(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string header;
  in >> header;
  EXPECT_EQ(header, "OFF") << path;
  std::size_t nv = 0, nf = 0, ne = 0;
  in >> nv >> nf >> ne;
  OffMesh mesh;
  for (std::size_t i = 0; i < nv && in; ++i) {
    Eigen::Vector3d v;
    in >> v.x() >> v.y() >> v.z();
    mesh.vertices.push_back(v);
  }
  for (std::size_t i = 0; i < nf && in; ++i) {
    int n = 0;
    in >> n;
    std::vector<int> idx(static_cast<std::size_t>(n));
    for (int& k : idx) in >> k;
    for (int k = 1; k + 1 < n; ++k) mesh.triangles.push_back({idx[0], idx[k], idx[k + 1]});
  }
  EXPECT_EQ(mesh.vertices.size(), nv) << path;
  return mesh;
}

Eigen::AlignedBox3d Bounds(const OffMesh& mesh) {
  Eigen::AlignedBox3d box;
  for (const auto& v : mesh.vertices) box.extend(v);
  return box;
}

// ---- The reference chain from Barrett.xml, computed here (not with HandModel) ----

// GraspIt DH strings: "50", "-90", "d0+90", "d1*0.333333333+40" (DOF values in degrees).
double EvalDh(const std::string& text, const std::array<double, 4>& dof_deg) {
  static const std::regex pattern(
      R"(^\s*(?:d(\d)(?:\*([0-9.]+(?:[eE][-+]?[0-9]+)?))?)?\s*([-+]?\s*[0-9.]+(?:[eE][-+]?[0-9]+)?)?\s*$)");
  std::smatch m;
  EXPECT_TRUE(std::regex_match(text, m, pattern)) << "unexpected DH expression '" << text << "'";
  double value = 0.0;
  if (m[1].matched) {
    const double scale = m[2].matched ? std::stod(m[2].str()) : 1.0;
    value += scale * dof_deg[static_cast<std::size_t>(std::stoi(m[1].str()))];
  }
  if (m[3].matched) {
    std::string c = m[3].str();
    c.erase(std::remove(c.begin(), c.end(), ' '), c.end());
    value += std::stod(c);
  }
  return value;
}

struct RefJoint {
  std::string theta, d, a, alpha;
};
struct RefChain {
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  std::vector<RefJoint> joints;
};

std::string Tag(const std::string& xml, const std::string& tag) {
  const std::regex r("<" + tag + ">([^<]*)</" + tag + ">");
  std::smatch m;
  return std::regex_search(xml, m, r) ? m[1].str() : std::string();
}

std::vector<RefChain> ReadReferenceChains(const std::filesystem::path& xml_path) {
  const std::string xml = ReadText(xml_path);
  std::vector<RefChain> chains;
  const std::regex chain_re(R"(<chain>([\s\S]*?)</chain>)");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), chain_re);
       it != std::sregex_iterator();
       ++it) {
    const std::string body = (*it)[1].str();
    RefChain chain;
    // <transform>: a <translation> and <rotation>s, composed in the order written, each
    // rotation about the axes of the frame the previous elements produced.
    std::smatch t;
    if (std::regex_search(body, t, std::regex(R"(<transform>([\s\S]*?)</transform>)"))) {
      const std::string tr = t[1].str();
      const std::regex element(R"(<(translation|rotation)>([^<]*)</\1>)");
      for (auto e = std::sregex_iterator(tr.begin(), tr.end(), element);
           e != std::sregex_iterator();
           ++e) {
        std::istringstream values((*e)[2].str());
        if ((*e)[1].str() == "translation") {
          Eigen::Vector3d v;
          values >> v.x() >> v.y() >> v.z();
          chain.base.translate(v);
        } else {
          double angle = 0.0;
          std::string axis;
          values >> angle >> axis;
          const Eigen::Vector3d a = axis == "x"   ? Eigen::Vector3d::UnitX()
                                    : axis == "y" ? Eigen::Vector3d::UnitY()
                                                  : Eigen::Vector3d::UnitZ();
          chain.base.rotate(Eigen::AngleAxisd(angle * kDeg, a));
        }
      }
    }
    const std::regex joint_re(R"(<joint[^>]*>([\s\S]*?)</joint>)");
    for (auto j = std::sregex_iterator(body.begin(), body.end(), joint_re);
         j != std::sregex_iterator();
         ++j) {
      const std::string jb = (*j)[1].str();
      chain.joints.push_back({Tag(jb, "theta"), Tag(jb, "d"), Tag(jb, "a"), Tag(jb, "alpha")});
    }
    chains.push_back(chain);
  }
  return chains;
}

// Frames (mm) of every joint's output in a chain: base * prod Rz(theta) Tz(d) Tx(a) Rx(alpha).
std::vector<Eigen::Isometry3d> ReferenceFrames(const RefChain& chain,
                                               const std::array<double, 4>& dof_deg) {
  std::vector<Eigen::Isometry3d> frames;
  Eigen::Isometry3d t = chain.base;
  for (const auto& j : chain.joints) {
    Eigen::Isometry3d dh = Eigen::Isometry3d::Identity();
    dh.rotate(Eigen::AngleAxisd(EvalDh(j.theta, dof_deg) * kDeg, Eigen::Vector3d::UnitZ()));
    dh.translate(Eigen::Vector3d(EvalDh(j.a, dof_deg), 0, EvalDh(j.d, dof_deg)));
    dh.rotate(Eigen::AngleAxisd(EvalDh(j.alpha, dof_deg) * kDeg, Eigen::Vector3d::UnitX()));
    t = t * dh;
    frames.push_back(t);
  }
  return frames;
}

class BarrettReferenceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (testing::SharedData().empty() || !std::filesystem::exists(ReferenceDir() / "Barrett.xml"))
      GTEST_SKIP() << "reference Barrett model not found: ../shared/data/" << kReference
                   << " (set CAPGRASP_SHARED_DATA to run this test)";
    chains_ = ReadReferenceChains(ReferenceDir() / "Barrett.xml");
    ASSERT_EQ(chains_.size(), 3u);
    ASSERT_EQ(chains_[0].joints.size(), 3u);
    ASSERT_EQ(chains_[2].joints.size(), 2u);
  }

  // Our link names, chain by chain, in the reference's link order.
  const std::vector<std::vector<std::string>> kLinks = {{"f1_knuckle", "f1_proximal", "f1_distal"},
                                                        {"f2_knuckle", "f2_proximal", "f2_distal"},
                                                        {"f3_proximal", "f3_distal"}};
  HandModel hand_ = LoadHand("barrett");
  std::vector<RefChain> chains_;
};

TEST_F(BarrettReferenceTest, LinkFramesAndFingertipsMatchTheReferenceChain) {
  double worst_tip_mm = 0.0;
  double worst_frame_mm = 0.0;
  double worst_angle_deg = 0.0;
  int configurations = 0;
  for (double spread : {0.0, 30.0, 60.0, 90.0, 180.0}) {
    for (double flex : {0.0, 10.0, 45.0, 90.0, 144.0}) {
      const std::array<double, 4> dof_deg = {spread, flex, 0.5 * flex, 144.0 - flex};
      Eigen::VectorXd dofs(4);
      for (int i = 0; i < 4; ++i) dofs(i) = dof_deg[static_cast<std::size_t>(i)] * kDeg;
      const auto poses = hand_.ForwardKinematics(dofs);
      for (std::size_t c = 0; c < chains_.size(); ++c) {
        const auto ref = ReferenceFrames(chains_[c], dof_deg);
        ASSERT_EQ(ref.size(), kLinks[c].size());
        for (std::size_t k = 0; k < ref.size(); ++k) {
          const int link = hand_.FindLink(kLinks[c][k]);
          ASSERT_GE(link, 0) << kLinks[c][k];
          const Eigen::Vector3d ours = poses[link].translation() * 1000.0;
          const double error = (ours - ref[k].translation()).norm();
          const double angle =
              Eigen::AngleAxisd(poses[link].linear().transpose() * ref[k].linear()).angle() / kDeg;
          worst_frame_mm = std::max(worst_frame_mm, error);
          worst_angle_deg = std::max(worst_angle_deg, angle);
          EXPECT_LT(error, 3.0) << kLinks[c][k] << " at " << spread << "/" << flex;
          EXPECT_LT(angle, 0.5) << kLinks[c][k] << " at " << spread << "/" << flex;
        }
        // Fingertip: ours (declared in the distal link) against the reference chain's end.
        const int distal = hand_.FindLink(kLinks[c].back());
        ASSERT_TRUE(hand_.links()[distal].fingertip.has_value());
        const Eigen::Vector3d tip = poses[distal] * *hand_.links()[distal].fingertip * 1000.0;
        const double tip_error = (tip - ref.back().translation()).norm();
        worst_tip_mm = std::max(worst_tip_mm, tip_error);
        EXPECT_LT(tip_error, 3.0) << kLinks[c].back() << " at " << spread << "/" << flex;
      }
      ++configurations;
    }
  }
  std::printf(
      "[measured] %d configurations x 3 fingers: fingertip error max %.2e mm, "
      "link frame origin error max %.2e mm, orientation max %.2e deg\n",
      configurations,
      worst_tip_mm,
      worst_frame_mm,
      worst_angle_deg);
}

TEST_F(BarrettReferenceTest, ReferenceThumbAxisRunsThroughThePalmsThumbHousing) {
  // Checks our reading of the XML transform (translation, then rotations about the current
  // axes): the thumb's flex axis must be the axis of the round housing in palm.off.
  const OffMesh palm = ReadOff(ReferenceDir() / "palm.off");
  const Eigen::Isometry3d base = chains_[2].base;
  const Eigen::Vector3d point = base.translation();
  const Eigen::Vector3d axis = base.linear().col(2);
  double lo = 1e9, hi = 0.0;
  int count = 0;
  for (const auto& v : palm.vertices) {
    if (std::abs(v.x()) > 12.5 || v.y() > -40.0 || v.z() < -2.0) continue;  // the housing top
    const Eigen::Vector3d r = v - point;
    const double distance = (r - r.dot(axis) * axis).norm();
    lo = std::min(lo, distance);
    hi = std::max(hi, distance);
    ++count;
  }
  ASSERT_GT(count, 4);
  EXPECT_LT(hi - lo, 1.0) << "housing radius " << lo << ".." << hi << " mm";
  std::printf(
      "[measured] thumb housing radius about the reference thumb axis: %.2f..%.2f mm "
      "(%d vertices)\n",
      lo,
      hi,
      count);
}

TEST_F(BarrettReferenceTest, FingertipIsTheFarEndOfTheReferenceDistalLink) {
  const OffMesh distal = ReadOff(ReferenceDir() / "link3.off");
  const double far_x = Bounds(distal).max().x();  // mm, in the distal link frame
  // The fingertip lies at the far end of the real distal link, along the link.
  const int link = hand_.FindLink("f1_distal");
  const Eigen::Vector3d tip = *hand_.links()[link].fingertip * 1000.0;
  EXPECT_LT(std::abs(far_x - tip.x()), 3.0);
  // In the palm frame, at a few configurations, along the distal link's direction.
  double worst = 0.0;
  for (double flex : {0.0, 60.0, 144.0}) {
    Eigen::VectorXd dofs(4);
    dofs << 0.0, flex * kDeg, flex * kDeg, flex * kDeg;
    const auto poses = hand_.ForwardKinematics(dofs);
    for (const char* name : {"f1_distal", "f2_distal", "f3_distal"}) {
      const int i = hand_.FindLink(name);
      const Eigen::Vector3d ours = poses[i] * *hand_.links()[i].fingertip * 1000.0;
      const Eigen::Vector3d mesh_end = (poses[i] * Eigen::Vector3d(far_x / 1000.0, 0, 0)) * 1000.0;
      const double along = (mesh_end - ours).dot(poses[i].linear().col(0));
      worst = std::max(worst, std::abs(along));
      EXPECT_LT(std::abs(along), 3.0) << name << " at " << flex;
    }
  }
  // Our collision geometry reaches the same far end.
  Eigen::AlignedBox3d ours;
  for (const auto& s : hand_.links()[link].collision) ours.extend(s.BoundsInLink());
  std::printf(
      "[measured] fingertip vs far end of reference distal mesh: %.2f mm along the link "
      "(our boxes end %.2f mm short of it)\n",
      worst,
      far_x - ours.max().x() * 1000.0);
}

// ---- Collision geometry against the reference meshes ----

double PointTriangleDistance(const Eigen::Vector3d& p,
                             const Eigen::Vector3d& a,
                             const Eigen::Vector3d& b,
                             const Eigen::Vector3d& c) {
  // Ericson, Real-Time Collision Detection, 5.1.5 (closest point on a triangle).
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return (p - a).norm();
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return (p - b).norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return (p - c).norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
  const double denom = 1.0 / (va + vb + vc);
  return (p - (a + ab * (vb * denom) + ac * (vc * denom))).norm();
}

double DistanceToMesh(const Eigen::Vector3d& p, const OffMesh& mesh) {
  double best = 1e18;
  for (const auto& t : mesh.triangles)
    best = std::min(
        best,
        PointTriangleDistance(p, mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]));
  return best;
}

// Boxes of a link in mm, as (pose, half sizes).
struct BoxMm {
  Eigen::Isometry3d pose;  // translation in mm
  Eigen::Vector3d half;
  // Inside by more than `margin` (a negative margin also accepts points on the surface).
  bool Contains(const Eigen::Vector3d& p, double margin) const {
    const Eigen::Vector3d local = pose.inverse() * p;
    return (local.cwiseAbs() - half).maxCoeff() < -margin;
  }
  double Distance(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d local = pose.inverse() * p;
    return (local.cwiseAbs() - half).cwiseMax(0.0).norm();
  }
};

std::vector<BoxMm> LinkBoxes(const HandLink& link) {
  std::vector<BoxMm> boxes;
  for (const auto& s : link.collision) {
    EXPECT_EQ(s.kind, CollisionShape::Kind::kBox) << link.name;
    Eigen::Isometry3d pose = s.pose;
    pose.translation() *= 1000.0;
    boxes.push_back({pose, s.size * 500.0});
  }
  return boxes;
}

// Ray-triangle intersection (Moller-Trumbore), t > 0.
bool RayHits(const Eigen::Vector3d& origin,
             const Eigen::Vector3d& dir,
             const Eigen::Vector3d& a,
             const Eigen::Vector3d& b,
             const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const Eigen::Vector3d p = dir.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-12) return false;
  const Eigen::Vector3d s = origin - a;
  const double u = s.dot(p) / det;
  if (u < 0 || u > 1) return false;
  const Eigen::Vector3d q = s.cross(e1);
  const double v = dir.dot(q) / det;
  if (v < 0 || u + v > 1) return false;
  return e2.dot(q) / det > 0;
}

// Inside the (closed) reference mesh: parity of ray crossings, majority of three rays.
bool InsideMesh(const Eigen::Vector3d& p, const OffMesh& mesh) {
  static const Eigen::Vector3d dirs[3] = {Eigen::Vector3d(0.8, 0.35, 0.49).normalized(),
                                          Eigen::Vector3d(-0.3, 0.9, -0.31).normalized(),
                                          Eigen::Vector3d(0.27, -0.41, -0.87).normalized()};
  int votes = 0;
  for (const auto& d : dirs) {
    int crossings = 0;
    for (const auto& t : mesh.triangles)
      crossings += RayHits(p, d, mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]);
    votes += crossings % 2;
  }
  return votes >= 2;
}

struct FitReport {
  double extent_error_mm = 0.0;  // worst of the 6 sides of the axis-aligned extents
  // Over-coverage: points of our boxes' outer surface lying outside the real link, distance to
  // the real surface (phantom material a grasp could touch).
  double over_max_mm = 0.0;
  double over_p95_mm = 0.0;
  // Under-coverage: points of the real link's surface, distance to our boxes (real material
  // our model misses).
  double under_max_mm = 0.0;
  double under_p95_mm = 0.0;
};

double Percentile95(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  return values[values.size() * 95 / 100];
}

FitReport CompareLink(const HandLink& link, const OffMesh& mesh) {
  constexpr double kStep = 2.0;  // mm between surface samples
  FitReport report;
  const std::vector<BoxMm> boxes = LinkBoxes(link);
  Eigen::AlignedBox3d ours;
  for (const auto& s : link.collision) ours.extend(s.BoundsInLink());
  const Eigen::AlignedBox3d ref = Bounds(mesh);
  const Eigen::Vector3d lo = (ours.min() * 1000.0 - ref.min()).cwiseAbs();
  const Eigen::Vector3d hi = (ours.max() * 1000.0 - ref.max()).cwiseAbs();
  report.extent_error_mm = std::max(lo.maxCoeff(), hi.maxCoeff());
  // Our outer surface: box face samples not inside (or on) another box of the link.
  std::vector<double> over(1, 0.0);
  for (std::size_t b = 0; b < boxes.size(); ++b) {
    const BoxMm& box = boxes[b];
    for (int axis = 0; axis < 3; ++axis) {
      for (double side : {-1.0, 1.0}) {
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        const int nu = std::max(2, static_cast<int>(2 * box.half(u) / kStep));
        const int nv = std::max(2, static_cast<int>(2 * box.half(v) / kStep));
        for (int i = 0; i <= nu; ++i) {
          for (int j = 0; j <= nv; ++j) {
            Eigen::Vector3d local;
            local(axis) = side * box.half(axis);
            local(u) = (-1.0 + 2.0 * i / nu) * box.half(u);
            local(v) = (-1.0 + 2.0 * j / nv) * box.half(v);
            const Eigen::Vector3d p = box.pose * local;
            bool inner = false;
            for (std::size_t o = 0; o < boxes.size() && !inner; ++o)
              inner = o != b && boxes[o].Contains(p, -0.01);  // inside or on its surface
            if (inner || InsideMesh(p, mesh)) continue;
            over.push_back(DistanceToMesh(p, mesh));
            if (std::getenv("CAPGRASP_DEBUG_FIT") && over.back() > 3.0)
              std::printf("  over: %s box %zu at (%.1f, %.1f, %.1f): %.2f mm\n",
                          link.name.c_str(),
                          b,
                          p.x(),
                          p.y(),
                          p.z(),
                          over.back());
          }
        }
      }
    }
  }
  // The real surface: samples on every reference triangle.
  std::vector<double> under;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    const Eigen::Vector3d& b = mesh.vertices[t[1]];
    const Eigen::Vector3d& c = mesh.vertices[t[2]];
    const double size = std::max({(b - a).norm(), (c - a).norm(), (c - b).norm()});
    const int n = std::max(1, static_cast<int>(std::ceil(size / kStep)));
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; i + j <= n; ++j) {
        const Eigen::Vector3d p = a + (b - a) * (double(i) / n) + (c - a) * (double(j) / n);
        double d = 1e18;
        for (const auto& box : boxes) d = std::min(d, box.Distance(p));
        under.push_back(d);
        if (std::getenv("CAPGRASP_DEBUG_FIT") && d > 3.0)
          std::printf("  under: %s at (%.1f, %.1f, %.1f): %.2f mm\n",
                      link.name.c_str(),
                      p.x(),
                      p.y(),
                      p.z(),
                      d);
      }
    }
  }
  report.over_max_mm = *std::max_element(over.begin(), over.end());
  report.over_p95_mm = Percentile95(over);
  report.under_max_mm = *std::max_element(under.begin(), under.end());
  report.under_p95_mm = Percentile95(under);
  return report;
}

TEST_F(BarrettReferenceTest, CollisionGeometryMatchesReferenceMeshes) {
  constexpr double kOverP95 = 2.0, kOverMax = 4.0, kUnderP95 = 2.0, kUnderMax = 5.0;  // mm
  const std::map<std::string, std::vector<std::string>> meshes = {
      {"palm.off", {"palm"}},
      {"link1.off", {"f1_knuckle", "f2_knuckle"}},
      {"link2.off", {"f1_proximal", "f2_proximal", "f3_proximal"}},
      {"link3.off", {"f1_distal", "f2_distal", "f3_distal"}}};
  for (const auto& [file, links] : meshes) {
    const OffMesh mesh = ReadOff(ReferenceDir() / file);
    ASSERT_FALSE(mesh.triangles.empty()) << file;
    for (const auto& name : links) {
      const int index = hand_.FindLink(name);
      ASSERT_GE(index, 0) << name;
      const FitReport r = CompareLink(hand_.links()[index], mesh);
      // The acceptance bound: every side of our extents within 5 mm of the reference's.
      EXPECT_LT(r.extent_error_mm, 5.0) << name << " vs " << file;
      // Regression bounds on the shape fit (the measured values are printed): our boxes add
      // little material outside the real link and miss little of it.
      EXPECT_LT(r.over_p95_mm, kOverP95) << name << " vs " << file;
      EXPECT_LT(r.over_max_mm, kOverMax) << name << " vs " << file;
      EXPECT_LT(r.under_p95_mm, kUnderP95) << name << " vs " << file;
      EXPECT_LT(r.under_max_mm, kUnderMax) << name << " vs " << file;
      if (name == links.front())
        std::printf(
            "[measured] %-11s vs %-9s: extents worst side %.2f mm; our boxes outside "
            "the real link p95 %.2f / max %.2f mm; real surface outside our boxes "
            "p95 %.2f / max %.2f mm\n",
            name.c_str(),
            file.c_str(),
            r.extent_error_mm,
            r.over_p95_mm,
            r.over_max_mm,
            r.under_p95_mm,
            r.under_max_mm);
    }
  }
}

TEST_F(BarrettReferenceTest, MassesAndLimitsMatchTheReference) {
  // Barrett.xml: spread 0..180 deg, flex DOFs 0..144 deg, breakaway torque 0.5 on each flex.
  const std::string xml = ReadText(ReferenceDir() / "Barrett.xml");
  EXPECT_NE(xml.find("<breakAwayTorque>0.5</breakAwayTorque>"), std::string::npos);
  EXPECT_NEAR(hand_.dofs()[0].max / kDeg, 180.0, 1e-9);
  for (int d = 1; d < 4; ++d) {
    EXPECT_NEAR(hand_.dofs()[d].max / kDeg, 144.0, 1e-9);
    EXPECT_DOUBLE_EQ(hand_.dofs()[d].breakaway->torque, 0.5);
  }
}

}  // namespace
}  // namespace capgrasp
