// Binary glTF 2.0 (GLB) of triangle meshes, what the server sends a browser or any glTF
// reader: one node per named mesh, positions float32 in metres, indices uint32, no normals or
// materials (a viewer shades flat, so a welded box keeps its sharp edges). A mesh without
// triangles becomes a node without a mesh, so node i is always the i-th input. Pure function:
// thread-safe.
#pragma once

#include <span>
#include <string>

#include "capgrasp/geometry/mesh.h"

namespace capgrasp::serve {

struct NamedMesh {
  std::string name;
  const Mesh* mesh = nullptr;
};

inline constexpr const char* kGlbContentType = "model/gltf-binary";

// Throws Error(kInvalidInput) naming the mesh for a triangle index out of range.
std::string MeshesToGlb(std::span<const NamedMesh> meshes);

}  // namespace capgrasp::serve
