// Loading meshes through assimp (OFF, OBJ, PLY, STL, COLLADA, glTF, ...): every mesh of the
// file is merged into one triangle mesh with its node transforms applied, converted to metres.
// Bad files (unreadable, empty, NaN/Inf, zero area, absurd sizes or counts) throw
// Error(kInvalidInput or kIo) with the file name and the reason. Thread-safe: each call has
// its own importer.
#pragma once

#include <filesystem>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/geometry/units.h"

namespace capgrasp {

struct MeshLoadOptions {
  // Units of the file's coordinates; vertices are multiplied by MetresPerUnit(units).
  LengthUnit units = LengthUnit::kMetre;
  // Files above these limits are rejected rather than loaded (protects the builder's memory).
  std::size_t max_vertices = 5'000'000;
  std::size_t max_triangles = 10'000'000;
  std::uintmax_t max_file_bytes = 1ull << 30;
  // Largest extent allowed after unit conversion (metres) and smallest; outside: rejected.
  double max_extent_m = 1000.0;
  double min_extent_m = 1e-6;
  // Remove triangles with zero area or repeated indices (they carry no surface).
  bool drop_degenerate_triangles = true;
};

Mesh LoadMesh(const std::filesystem::path& path, const MeshLoadOptions& options = {});

// Validates a mesh (non-empty, finite, indices in range, non-zero area, extents in range);
// throws Error(kInvalidInput) starting with `what` and the reason.
void ValidateMesh(const Mesh& mesh, const MeshLoadOptions& options, const std::string& what);

// True when assimp (as configured here) can read files with this extension.
bool IsMeshFileExtension(const std::filesystem::path& path);

}  // namespace capgrasp
