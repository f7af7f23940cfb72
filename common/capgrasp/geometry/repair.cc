#include "capgrasp/geometry/repair.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>
#include <unordered_map>
#include <vector>

#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

bool LexLess(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  if (a.x() != b.x()) return a.x() < b.x();
  if (a.y() != b.y()) return a.y() < b.y();
  return a.z() < b.z();
}

struct Cell {
  std::int64_t x, y, z;
  bool operator==(const Cell&) const = default;
};
struct CellHash {
  std::size_t operator()(const Cell& c) const {
    std::uint64_t h = static_cast<std::uint64_t>(c.x) * 0x9E3779B97F4A7C15ull;
    h ^= static_cast<std::uint64_t>(c.y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint64_t>(c.z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h);
  }
};

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int Find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void Join(int a, int b) { parent[Find(a)] = Find(b); }
};

constexpr int kBoundary = -1;
constexpr int kNonManifold = -2;

// Welds the used vertices of `mesh`: new_index[i] for input vertex i (-1 when unused), the kept
// vertices in lexicographic order.
std::vector<Eigen::Vector3f> Weld(const Mesh& mesh,
                                  double relative_tolerance,
                                  std::vector<int>& new_index,
                                  RepairStats& st) {
  const int nv = static_cast<int>(mesh.vertices.size());
  std::vector<char> used(nv, 0);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    if (tri.minCoeff() < 0 || tri.maxCoeff() >= nv)
      ThrowInvalid("mesh repair: triangle " + std::to_string(t) + " refers to a missing vertex");
    for (int k = 0; k < 3; ++k) used[tri[k]] = 1;
  }
  std::vector<int> order;
  for (int i = 0; i < nv; ++i)
    if (used[i]) order.push_back(i);
  st.unused_vertices = nv - order.size();
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const auto &pa = mesh.vertices[a], &pb = mesh.vertices[b];
    if (pa != pb) return LexLess(pa, pb);
    return a < b;
  });
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (int i : order) {
    lo = lo.cwiseMin(mesh.vertices[i].cast<double>());
    hi = hi.cwiseMax(mesh.vertices[i].cast<double>());
  }
  const double tol = order.empty() ? 0.0 : relative_tolerance * (hi - lo).norm();
  st.weld_tolerance_m = tol;
  new_index.assign(nv, -1);
  std::vector<Eigen::Vector3f> kept;
  if (!(tol > 0)) {
    for (int i : order) {
      if (!kept.empty() && kept.back() == mesh.vertices[i]) {
        ++st.vertices_welded;
      } else {
        kept.push_back(mesh.vertices[i]);
      }
      new_index[i] = static_cast<int>(kept.size()) - 1;
    }
    return kept;
  }
  // Cells of the tolerance's size: a vertex's partners lie in its cell or the 26 around it.
  std::unordered_map<Cell, std::vector<int>, CellHash> cells;
  cells.reserve(order.size());
  for (int i : order) {
    const Eigen::Vector3d p = mesh.vertices[i].cast<double>();
    const Eigen::Vector3d q = ((p - lo) / tol).array().floor();
    const Cell c{static_cast<std::int64_t>(q.x()),
                 static_cast<std::int64_t>(q.y()),
                 static_cast<std::int64_t>(q.z())};
    int found = -1;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells.find({c.x + dx, c.y + dy, c.z + dz});
          if (it == cells.end()) continue;
          for (int j : it->second)
            if ((found < 0 || j < found) && (kept[j].cast<double>() - p).norm() <= tol) found = j;
        }
    if (found >= 0) {
      ++st.vertices_welded;
    } else {
      found = static_cast<int>(kept.size());
      kept.push_back(mesh.vertices[i]);
      cells[c].push_back(found);
    }
    new_index[i] = found;
  }
  return kept;
}

// Twice the area vector of a face (its winding's normal times twice its area).
Eigen::Vector3d AreaVector(const std::vector<Eigen::Vector3f>& v, const std::array<int, 3>& f) {
  const Eigen::Vector3d a = v[f[0]].cast<double>();
  return (v[f[1]].cast<double>() - a).cross(v[f[2]].cast<double>() - a);
}

}  // namespace

Mesh FaceReversed(const Mesh& mesh) {
  Mesh out = mesh;
  for (auto& t : out.triangles) std::swap(t[1], t[2]);
  return out;
}

Mesh RepairMesh(const Mesh& mesh, const RepairOptions& options, RepairStats* stats_out) {
  if (!(options.weld_tolerance >= 0 && options.weld_tolerance <= 1e-2))
    ThrowInvalid("mesh repair: weld_tolerance " + std::to_string(options.weld_tolerance) +
                 " is outside [0, 0.01] (a fraction of the bounding-box diagonal)");
  const auto start = std::chrono::steady_clock::now();
  RepairStats st;
  st.input_vertices = mesh.vertices.size();
  st.input_triangles = mesh.triangles.size();
  std::vector<int> new_index;
  const std::vector<Eigen::Vector3f> vertices = Weld(mesh, options.weld_tolerance, new_index, st);

  // Faces on the welded vertices, each rotated to start at its smallest index (winding kept).
  using Face = std::array<int, 3>;
  std::vector<Face> faces;
  faces.reserve(mesh.triangles.size());
  for (const auto& tri : mesh.triangles) {
    Face f = {new_index[tri[0]], new_index[tri[1]], new_index[tri[2]]};
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) {
      ++st.degenerate_faces;
      continue;
    }
    std::rotate(f.begin(), std::min_element(f.begin(), f.end()), f.end());
    if (!(AreaVector(vertices, f).norm() > 0)) {
      ++st.degenerate_faces;
      continue;
    }
    faces.push_back(f);
  }
  // Sorted by their vertex sets, so the order does not depend on the input's; one face kept
  // per vertex set.
  auto sorted = [](const Face& f) { return f[1] < f[2] ? f : Face{f[0], f[2], f[1]}; };
  std::sort(faces.begin(), faces.end(), [&](const Face& a, const Face& b) {
    const Face sa = sorted(a), sb = sorted(b);
    return sa != sb ? sa < sb : a < b;
  });
  {
    const std::size_t before = faces.size();
    faces.erase(std::unique(faces.begin(),
                            faces.end(),
                            [&](const Face& a, const Face& b) { return sorted(a) == sorted(b); }),
                faces.end());
    st.duplicate_faces = before - faces.size();
  }
  if (faces.empty()) ThrowInvalid("mesh repair: no face left (every face is degenerate)");
  const int nf = static_cast<int>(faces.size());

  // Edges: neighbour[f][k] across the edge from corner k to corner k + 1.
  struct EdgeRecord {
    std::uint64_t key;
    int face, corner;
  };
  std::vector<EdgeRecord> edges;
  edges.reserve(3 * faces.size());
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint32_t>(faces[f][k]);
      const auto b = static_cast<std::uint32_t>(faces[f][(k + 1) % 3]);
      edges.push_back({(static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b), f, k});
    }
  std::sort(edges.begin(), edges.end(), [](const EdgeRecord& a, const EdgeRecord& b) {
    return a.key != b.key     ? a.key < b.key
           : a.face != b.face ? a.face < b.face
                              : a.corner < b.corner;
  });
  std::vector<std::array<int, 3>> neighbour(nf, {kBoundary, kBoundary, kBoundary});
  UnionFind boundary_chains(vertices.size());
  std::vector<char> on_boundary(vertices.size(), 0);
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j].key == edges[i].key) ++j;
    const std::size_t count = j - i;
    if (count == 1) {
      ++st.boundary_edges;
      const int a = static_cast<int>(edges[i].key >> 32);
      const int b = static_cast<int>(edges[i].key & 0xffffffffu);
      boundary_chains.Join(a, b);
      on_boundary[a] = on_boundary[b] = 1;
    } else if (count == 2) {
      neighbour[edges[i].face][edges[i].corner] = edges[i + 1].face;
      neighbour[edges[i + 1].face][edges[i + 1].corner] = edges[i].face;
    } else {
      ++st.non_manifold_edges;
      for (std::size_t e = i; e < j; ++e) neighbour[edges[e].face][edges[e].corner] = kNonManifold;
    }
    i = j;
  }
  for (std::size_t v = 0; v < vertices.size(); ++v)
    if (on_boundary[v] && boundary_chains.Find(static_cast<int>(v)) == static_cast<int>(v))
      ++st.boundary_loops;

  // Does face g, as stored, run from a to b?
  auto runs = [&](int g, int a, int b) {
    const Face& f = faces[g];
    for (int k = 0; k < 3; ++k)
      if (f[k] == a && f[(k + 1) % 3] == b) return true;
    return false;
  };
  // flip[f]: face f's final winding is its stored one reversed.
  std::vector<char> flip(nf, 0);
  std::vector<int> component(nf, -1);
  std::vector<int> queue;
  int components = 0;
  for (int seed = 0; seed < nf; ++seed) {
    if (component[seed] >= 0) continue;
    // The seed starts in ascending order, whatever the input's winding.
    flip[seed] = faces[seed][1] > faces[seed][2];
    component[seed] = components;
    queue.assign(1, seed);
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const int f = queue[q];
      // Neighbours in face order, not corner order (which follows the input's winding): where
      // an edge must conflict, the same one does for either winding.
      std::array<int, 3> corners = {0, 1, 2};
      std::sort(corners.begin(), corners.end(), [&](int x, int y) {
        return neighbour[f][x] < neighbour[f][y];
      });
      for (int k : corners) {
        const int g = neighbour[f][k];
        if (g < 0 || component[g] >= 0) continue;
        int a = faces[f][k], b = faces[f][(k + 1) % 3];
        if (flip[f]) std::swap(a, b);
        // Agreeing faces run the shared edge in opposite directions.
        flip[g] = runs(g, a, b);
        component[g] = components;
        queue.push_back(g);
      }
    }
    ++components;
  }
  st.components = static_cast<std::size_t>(components);

  std::vector<char> open(components, 0);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int g = neighbour[f][k];
      if (g < 0) {
        open[component[f]] = 1;
      } else if (f < g) {
        int a = faces[f][k], b = faces[f][(k + 1) % 3];
        if (flip[f]) std::swap(a, b);
        if (runs(g, a, b) != static_cast<bool>(flip[g])) {
          ++st.conflicting_edges;
          open[component[f]] = 1;
        }
      }
    }

  // Turn each component: six times its signed volume seen from the box centre (for a closed
  // component the centre does not matter), and its area vector for the flat case.
  Eigen::Vector3d lo = vertices[0].cast<double>(), hi = lo;
  for (const auto& v : vertices) {
    lo = lo.cwiseMin(v.cast<double>());
    hi = hi.cwiseMax(v.cast<double>());
  }
  const Eigen::Vector3d centre = (lo + hi) / 2;
  std::vector<double> volume6(components, 0), volume_scale(components, 0);
  std::vector<Eigen::Vector3d> area(components, Eigen::Vector3d::Zero());
  std::vector<double> area_scale(components, 0);
  for (int f = 0; f < nf; ++f) {
    Face w = faces[f];
    if (flip[f]) std::swap(w[1], w[2]);
    const Eigen::Vector3d a = vertices[w[0]].cast<double>() - centre;
    const Eigen::Vector3d b = vertices[w[1]].cast<double>() - centre;
    const Eigen::Vector3d c = vertices[w[2]].cast<double>() - centre;
    const double v6 = a.dot(b.cross(c));
    const Eigen::Vector3d av = (b - a).cross(c - a);
    volume6[component[f]] += v6;
    volume_scale[component[f]] += std::abs(v6);
    area[component[f]] += av;
    area_scale[component[f]] += av.norm();
  }
  std::vector<char> turn(components, 0);
  for (int c = 0; c < components; ++c) {
    if (std::abs(volume6[c]) > 1e-9 * volume_scale[c]) {
      turn[c] = volume6[c] < 0;
    } else if (area[c].norm() > 1e-9 * area_scale[c]) {
      Eigen::Index i;
      area[c].cwiseAbs().maxCoeff(&i);
      turn[c] = area[c][i] < 0;
    }
  }
  std::vector<std::size_t> kept_winding(components, 0), reversed_winding(components, 0);
  for (int f = 0; f < nf; ++f) {
    if (turn[component[f]]) flip[f] = !flip[f];
    (flip[f] ? reversed_winding : kept_winding)[component[f]]++;
  }
  for (int c = 0; c < components; ++c) {
    if (!open[c]) ++st.closed_components;
    st.faces_flipped += reversed_winding[c];
    if (reversed_winding[c] > 0 && kept_winding[c] > 0)
      ++st.components_made_consistent;
    else if (reversed_winding[c] > 0)
      ++st.components_reversed;
  }

  Mesh out;
  out.vertices = vertices;
  out.triangles.reserve(faces.size());
  for (int f = 0; f < nf; ++f) {
    const Face& w = faces[f];
    out.triangles.emplace_back(w[0], flip[f] ? w[2] : w[1], flip[f] ? w[1] : w[2]);
  }
  // Welding can leave vertices of dropped faces unused: renumber, keeping the order.
  std::vector<int> remap(out.vertices.size(), -1);
  std::vector<Eigen::Vector3f> used;
  used.reserve(out.vertices.size());
  std::vector<char> is_used(out.vertices.size(), 0);
  for (const auto& t : out.triangles)
    for (int k = 0; k < 3; ++k) is_used[t[k]] = 1;
  for (std::size_t i = 0; i < out.vertices.size(); ++i)
    if (is_used[i]) {
      remap[i] = static_cast<int>(used.size());
      used.push_back(out.vertices[i]);
    }
  if (used.size() != out.vertices.size()) {
    for (auto& t : out.triangles)
      for (int k = 0; k < 3; ++k) t[k] = remap[t[k]];
    out.vertices = std::move(used);
  }
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (stats_out) *stats_out = st;
  return out;
}

}  // namespace capgrasp
