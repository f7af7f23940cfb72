// 3D Zernike descriptors (Novotni & Klein, "3D Zernike Descriptors for Content Based Shape
// Retrieval", 2003): the seed paper's baseline for whole-model retrieval.
//
// Steps:
//  1. Normalise: translate the area-weighted surface centroid to the origin and scale so the
//     farthest vertex lies on the unit sphere (a surface measure, because benchmark meshes are
//     often open polygon soups with no defined inside).
//  2. Voxelise the SURFACE SHELL (not the solid): a voxel of an N^3 grid over [-1, 1]^3 is set
//     when a point of a dense sampling of some triangle (spacing a third of a voxel, along
//     lines parallel to the longest edge) falls in it. Chosen over a solid (ray-parity)
//     voxelisation because parity fails on the open meshes of PSB-like collections.
//  3. The grid function f (1 on the shell, normalised to unit mass so the descriptor does not
//     depend on resolution or surface area) is projected onto orthonormal 3D Zernike functions
//     Z_nl^m(x) = R_nl(r) Y_l^m(theta, phi): R_nl(r) = sqrt(2n + 3) r^l P_k^(0, l+1/2)(2r^2 - 1),
//     k = (n - l) / 2, normalised so that int_0^1 R_nl^2 r^2 dr = 1, and Y_l^m orthonormal on the
//     sphere: Omega_nl^m = sum over voxels of f(x) conj(Z_nl^m(x)) (voxel centres, r <= 1).
//  4. Rotation-invariant norms F_nl = ||Omega_nl|| = sqrt(sum_{m=-l..l} |Omega_nl^m|^2) for
//     0 <= l <= n <= order, n - l even: 121 values for order 20, ordered by n then l.
// Distance: Euclidean (L2) between descriptors.
// Invariance: exact for the continuous moments; on the grid, rotating a model changes the
// descriptor by the voxelisation error only (a few percent at 64^3; see the tests).
// Pure functions; thread-safe; deterministic.
#pragma once

#include <vector>

#include "capgrasp/geometry/mesh.h"

namespace capgrasp::eval {

struct ZernikeOptions {
  // Voxels per side of the grid over [-1, 1]^3, in [8, 512].
  int grid = 64;
  // Largest moment order n, in [0, 40].
  int order = 20;
  // true: a voxel's value is the surface area inside it (less aliasing under rotation);
  // false: 1 for every voxel the surface touches (a binary shell, as Novotni & Klein).
  bool area_weighted = true;

  // Throws Error(kInvalidInput) naming the bad field.
  void Validate() const;
};

// Number of descriptor values (n, l) for `order`: 121 for 20.
int ZernikeDescriptorSize(int order);

// The descriptor of a mesh. Throws Error(kInvalidInput) for an empty mesh, a mesh of zero
// extent or non-finite vertices.
std::vector<double> ZernikeDescriptor(const Mesh& mesh, const ZernikeOptions& options = {});

// The occupied voxels of the normalised shell (index x + N (y + N z)), ascending: exposed for
// tests and pictures.
std::vector<int> ShellVoxels(const Mesh& mesh, int grid);

// Moments of a given set of voxel centres with weights (sum of weights = the function's mass):
// the norms F_nl, ordered as ZernikeDescriptor. Points outside the unit ball are ignored.
std::vector<double> ZernikeNorms(const std::vector<Eigen::Vector3d>& points,
                                 const std::vector<double>& weights,
                                 int order);

// Euclidean distance; throws Error(kInvalidInput) for different lengths.
double L2Distance(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace capgrasp::eval
