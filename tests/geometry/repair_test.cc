// Mesh repair: welding, dropped faces, consistent and outward orientation, and the canonical
// result that does not depend on the input's winding, vertex order or face order.
#include "capgrasp/geometry/repair.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "capgrasp/geometry/stats.h"
#include "capgrasp/util/error.h"
#include "test_support.h"

namespace capgrasp {
namespace {

// Six times the signed volume as seen from `c`.
double Volume6(const Mesh& m, const Eigen::Vector3d& c = Eigen::Vector3d::Zero()) {
  double v = 0;
  for (const auto& t : m.triangles)
    v += (m.vertices[t[0]].cast<double>() - c)
             .dot((m.vertices[t[1]].cast<double>() - c).cross(m.vertices[t[2]].cast<double>() - c));
  return v;
}

void ExpectSameMesh(const Mesh& a, const Mesh& b) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  ASSERT_EQ(a.triangles.size(), b.triangles.size());
  for (std::size_t i = 0; i < a.vertices.size(); ++i) ASSERT_EQ(a.vertices[i], b.vertices[i]) << i;
  for (std::size_t i = 0; i < a.triangles.size(); ++i)
    ASSERT_EQ(a.triangles[i], b.triangles[i]) << i;
}

// Each face with its own three vertices (as STL files and some OBJ exporters write meshes).
Mesh Unshared(const Mesh& m) {
  Mesh out;
  for (const auto& t : m.triangles) {
    const int base = static_cast<int>(out.vertices.size());
    for (int k = 0; k < 3; ++k) out.vertices.push_back(m.vertices[t[k]]);
    out.triangles.emplace_back(base, base + 1, base + 2);
  }
  return out;
}

// The vertices renumbered and the faces reordered and rotated at random.
Mesh Shuffled(const Mesh& m, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<int> perm(m.vertices.size());
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), rng);
  Mesh out;
  out.vertices.resize(m.vertices.size());
  for (std::size_t i = 0; i < perm.size(); ++i) out.vertices[perm[i]] = m.vertices[i];
  for (const auto& t : m.triangles) {
    Eigen::Vector3i s(perm[t[0]], perm[t[1]], perm[t[2]]);
    const int r = static_cast<int>(rng() % 3);
    out.triangles.emplace_back(s[r], s[(r + 1) % 3], s[(r + 2) % 3]);
  }
  std::shuffle(out.triangles.begin(), out.triangles.end(), rng);
  return out;
}

TEST(Repair, ClosedMeshIsKeptAndCounted) {
  RepairStats st;
  const Mesh box = MakeBox({0.1, 0.05, 0.02});
  const Mesh r = RepairMesh(box, {}, &st);
  EXPECT_EQ(r.num_vertices(), 8u);
  EXPECT_EQ(r.num_triangles(), 12u);
  EXPECT_EQ(st.components, 1u);
  EXPECT_EQ(st.closed_components, 1u);
  EXPECT_TRUE(st.closed());
  EXPECT_EQ(st.faces_flipped, 0u);
  EXPECT_EQ(st.components_reversed, 0u);
  EXPECT_EQ(st.boundary_edges, 0u);
  EXPECT_EQ(st.boundary_loops, 0u);
  EXPECT_EQ(st.non_manifold_edges, 0u);
  EXPECT_NEAR(Volume6(r) / 6, 0.1 * 0.05 * 0.02, 1e-12);
  EXPECT_NEAR(st.weld_tolerance_m, 1e-6 * std::sqrt(0.01 + 0.0025 + 0.0004), 1e-12);
}

TEST(Repair, ReversedHalfReversedAndShuffledGiveTheSameMesh) {
  Mesh mesh = MakeSphere(0.04, 24, 12);
  Mesh handle = MakeBox({0.01, 0.03, 0.05});
  handle.Transform(Eigen::Affine3d(Eigen::Translation3d(0.06, 0, 0)));
  mesh.Append(handle);
  RepairStats a, b, c, d;
  const Mesh ra = RepairMesh(mesh, {}, &a);
  const Mesh rb = RepairMesh(FaceReversed(mesh), {}, &b);
  const Mesh rc = RepairMesh(testing::HalfReversed(mesh, 7), {}, &c);
  const Mesh rd = RepairMesh(Shuffled(testing::HalfReversed(Unshared(mesh), 3), 11), {}, &d);
  ExpectSameMesh(ra, rb);
  ExpectSameMesh(ra, rc);
  ExpectSameMesh(ra, rd);
  EXPECT_GT(Volume6(ra), 0);
  EXPECT_EQ(a.components, 2u);
  EXPECT_EQ(a.closed_components, 2u);
  EXPECT_EQ(a.faces_flipped, 0u);
  EXPECT_EQ(b.faces_flipped, mesh.num_triangles());
  EXPECT_EQ(b.components_reversed, 2u);
  EXPECT_EQ(b.components_made_consistent, 0u);
  EXPECT_EQ(c.components_made_consistent, 2u);
  EXPECT_GT(c.faces_flipped, mesh.num_triangles() / 4);
  EXPECT_LT(c.faces_flipped, 3 * mesh.num_triangles() / 4);
  // Every face its own vertices: welded back to the shared ones.
  EXPECT_EQ(d.vertices_welded, 3 * mesh.num_triangles() - mesh.num_vertices());
  EXPECT_TRUE(d.closed());
  // Statistics of the repaired meshes agree; the half-reversed input alone is not closed.
  EXPECT_FALSE(ComputeMeshStats(testing::HalfReversed(mesh, 7)).closed);
  const MeshStats sa = ComputeMeshStats(ra), sc = ComputeMeshStats(rc);
  EXPECT_TRUE(sc.closed);
  EXPECT_EQ(sa.volume_m3, sc.volume_m3);
  EXPECT_EQ(sa.center_of_mass, sc.center_of_mass);
}

TEST(Repair, TwoComponentsAreTurnedOutwardEachOnItsOwn) {
  Mesh mesh = MakeBox({0.02, 0.02, 0.02});
  Mesh inward = FaceReversed(MakeSphere(0.01, 16, 8));
  inward.Transform(Eigen::Affine3d(Eigen::Translation3d(0.05, 0, 0)));
  mesh.Append(inward);
  RepairStats st;
  const Mesh r = RepairMesh(mesh, {}, &st);
  EXPECT_EQ(st.components, 2u);
  EXPECT_EQ(st.components_reversed, 1u);
  EXPECT_EQ(st.faces_flipped, inward.num_triangles());
  EXPECT_EQ(OutwardNormalSign(r), 1);
  EXPECT_EQ(OutwardNormalSign(mesh), 0);  // parts wound both ways: no sign to trust
}

TEST(Repair, WeldsWithinTheToleranceScaledToTheMesh) {
  // Two triangles sharing an edge whose copies are a fraction of the diagonal apart.
  auto pair = [](double gap) {
    Mesh m;
    m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
    m.vertices.push_back(Eigen::Vector3f(1 + gap, 0, 0));
    m.vertices.push_back(Eigen::Vector3f(0, 1 + gap, 0));
    m.triangles = {{0, 1, 2}, {4, 3, 5}};
    return m;
  };
  const double diag = std::sqrt(2.0);
  for (double scale : {1e-3, 1.0, 1e3}) {
    RepairStats near, far;
    Mesh a = pair(0.5e-6 * diag), b = pair(2e-6 * diag);
    a.Scale(scale);
    b.Scale(scale);
    RepairMesh(a, {}, &near);
    RepairMesh(b, {}, &far);
    EXPECT_EQ(near.vertices_welded, 2u) << scale;
    EXPECT_EQ(near.boundary_edges, 4u) << scale;
    EXPECT_EQ(near.components, 1u) << scale;
    EXPECT_EQ(far.vertices_welded, 0u) << scale;
    EXPECT_EQ(far.components, 2u) << scale;
    EXPECT_EQ(far.boundary_edges, 6u) << scale;
  }
  RepairStats exact;
  RepairMesh(pair(0), {.weld_tolerance = 0}, &exact);
  EXPECT_EQ(exact.vertices_welded, 2u);
  EXPECT_THROW(RepairMesh(pair(0), {.weld_tolerance = -1}), Error);
  EXPECT_THROW(RepairMesh(pair(0), {.weld_tolerance = 0.5}), Error);
}

TEST(Repair, DegenerateAndDuplicateFacesAreDropped) {
  Mesh box = MakeBox({0.1, 0.1, 0.1});
  const std::size_t n = box.num_triangles();
  box.triangles.push_back(box.triangles[0]);  // duplicate
  box.triangles.emplace_back(box.triangles[1][0], box.triangles[1][2], box.triangles[1][1]);
  box.triangles.emplace_back(0, 0, 1);                              // repeated
  box.vertices.push_back((box.vertices[0] + box.vertices[1]) / 2);  // collinear
  box.triangles.emplace_back(0, 1, static_cast<int>(box.vertices.size()) - 1);
  box.vertices.push_back(Eigen::Vector3f(5, 5, 5));  // unused
  RepairStats st;
  const Mesh r = RepairMesh(box, {}, &st);
  EXPECT_EQ(r.num_triangles(), n);
  EXPECT_EQ(st.duplicate_faces, 2u);
  EXPECT_EQ(st.degenerate_faces, 2u);
  EXPECT_EQ(st.unused_vertices, 1u);
  EXPECT_TRUE(st.closed());
  EXPECT_EQ(r.num_vertices(), 8u);
  Mesh flat;
  flat.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.triangles = {{0, 1, 2}};
  EXPECT_THROW(RepairMesh(flat), Error);
}

TEST(Repair, OpenComponentsFaceAwayFromTheCentre) {
  // A box without its top: an open cup, one boundary loop of 4 edges.
  Mesh cup = MakeBox({0.1, 0.1, 0.1});
  std::vector<Eigen::Vector3i> kept;
  for (std::size_t t = 0; t < cup.num_triangles(); ++t)
    if (cup.TriangleNormal(t).z() < 0.9) kept.push_back(cup.triangles[t]);
  cup.triangles = kept;
  for (const Mesh& input : {cup, FaceReversed(cup), testing::HalfReversed(cup, 5)}) {
    RepairStats st;
    const Mesh r = RepairMesh(input, {}, &st);
    EXPECT_EQ(st.closed_components, 0u);
    EXPECT_EQ(st.boundary_edges, 4u);
    EXPECT_EQ(st.boundary_loops, 1u);
    EXPECT_GT(Volume6(r), 0);  // outward, as the closed box was
    EXPECT_EQ(OutwardNormalSign(r), 0);
    ExpectSameMesh(r, RepairMesh(cup));
  }
  // A flat square through the centre: its normal's largest coordinate positive.
  Mesh sheet;
  sheet.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  sheet.triangles = {{0, 2, 1}, {0, 3, 2}};  // facing -z
  const Mesh r = RepairMesh(sheet);
  EXPECT_GT(r.TriangleNormal(0).z(), 0.99);
  EXPECT_GT(r.TriangleNormal(1).z(), 0.99);
}

TEST(Repair, NonManifoldAndNonOrientableEdgesAreCounted) {
  // Three triangles on one edge: a non-manifold edge, three components.
  Mesh fan;
  fan.vertices = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {-1, 0, 0}, {0, 1, 0}};
  fan.triangles = {{0, 1, 2}, {0, 1, 3}, {1, 0, 4}};
  RepairStats st;
  RepairMesh(fan, {}, &st);
  EXPECT_EQ(st.non_manifold_edges, 1u);
  EXPECT_EQ(st.components, 3u);
  // A Moebius strip of 12 quads: one edge cannot agree, whatever the winding.
  Mesh strip;
  const int n = 12;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n, w = 0.3;
    for (int s : {-1, 1}) {
      const double r = 1 + s * w * std::cos(a / 2);
      strip.vertices.emplace_back(r * std::cos(a), r * std::sin(a), s * w * std::sin(a / 2));
    }
  }
  for (int i = 0; i < n; ++i) {
    int a0 = 2 * i, a1 = 2 * i + 1, b0 = 2 * ((i + 1) % n), b1 = b0 + 1;
    if (i == n - 1) std::swap(b0, b1);  // the half twist
    strip.triangles.emplace_back(a0, b0, b1);
    strip.triangles.emplace_back(a0, b1, a1);
  }
  RepairMesh(strip, {}, &st);
  EXPECT_EQ(st.components, 1u);
  EXPECT_EQ(st.conflicting_edges, 1u);
  EXPECT_EQ(st.closed_components, 0u);
  EXPECT_EQ(st.boundary_loops, 1u);  // a Moebius strip has one boundary
  // Which edge conflicts does not depend on the winding, the face order or the vertex order.
  ExpectSameMesh(RepairMesh(strip), RepairMesh(FaceReversed(strip)));
  ExpectSameMesh(RepairMesh(strip), RepairMesh(Shuffled(testing::HalfReversed(strip, 2), 4)));
}

TEST(Repair, OutwardNormalSign) {
  const Mesh box = MakeBox({0.1, 0.1, 0.1});
  EXPECT_EQ(OutwardNormalSign(box), 1);
  EXPECT_EQ(OutwardNormalSign(FaceReversed(box)), -1);
  Mesh open = box;
  open.triangles.pop_back();
  EXPECT_EQ(OutwardNormalSign(open), 0);
  EXPECT_EQ(OutwardNormalSign(Mesh{}), 0);
}

}  // namespace
}  // namespace capgrasp
