// Mesh: one triangle mesh in SI units (metres), a plain value type. Vertices are float (what
// Embree consumes); statistics are accumulated in double. Also: meshes made in code with
// known answers (box, UV sphere, cylinder), used by tests and benchmarks.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace capgrasp {

struct Mesh {
  std::vector<Eigen::Vector3f> vertices;   // metres
  std::vector<Eigen::Vector3i> triangles;  // indices into vertices, counter-clockwise outward

  std::size_t num_vertices() const { return vertices.size(); }
  std::size_t num_triangles() const { return triangles.size(); }
  bool empty() const { return triangles.empty(); }

  // Applies x -> transform * x to every vertex.
  void Transform(const Eigen::Affine3d& transform);
  // Multiplies every vertex by `factor` (about the origin).
  void Scale(double factor);
  // Appends another mesh's vertices and triangles.
  void Append(const Mesh& other);
  // Unit (outward) normal of triangle t; zero for a degenerate triangle.
  Eigen::Vector3d TriangleNormal(std::size_t t) const;
  double TriangleArea(std::size_t t) const;
};

// Axis-aligned box centred at the origin with the given full side lengths (closed, 12 triangles).
Mesh MakeBox(const Eigen::Vector3d& size);
// UV sphere centred at the origin (closed). Enclosed volume converges to 4/3 pi r^3.
Mesh MakeSphere(double radius, int slices = 64, int stacks = 32);
// Cylinder along z, centred at the origin, closed with caps.
Mesh MakeCylinder(double radius, double height, int slices = 64);

}  // namespace capgrasp
