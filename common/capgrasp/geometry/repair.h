// Mesh repair at ingest: meshes as they come (wound inward, half reversed, with duplicated
// vertices and faces) made into one canonical, consistently oriented mesh. Pure functions on
// value types; thread-safe.
//
// RepairMesh, in order:
//  1. Weld: vertices no farther apart than weld_tolerance x the bounding-box diagonal become
//     one (visited in lexicographic coordinate order, each joins the first kept vertex within
//     the tolerance); vertices no triangle uses are dropped.
//  2. Drop degenerate faces (two corners welded into one, or zero area) and duplicate faces
//     (the same three vertices, whatever their order: one is kept).
//  3. Orient: components are the faces connected across manifold edges (edges of exactly two
//     faces); within a component every face is turned to agree with the face it was reached
//     from (breadth-first from the component's first face), so a consistently wound input and
//     its face-reversed copy give the same faces. A manifold edge whose two faces still
//     disagree (a non-orientable component) is counted as a conflict; edges of three or more
//     faces are non-manifold and join nothing.
//  4. Turn each component as a whole: a closed one (no boundary, non-manifold or conflicting
//     edge) outward, to a positive signed volume; an open one away from the mesh's centre
//     (the bounding-box centre), to a positive signed volume of the cone from that centre over
//     the component; when that volume vanishes (a flat sheet through the centre), so that its
//     area-weighted normal has its largest coordinate positive.
//  5. Canonical output: vertices in lexicographic coordinate order, faces sorted by their
//     vertices, each starting at its smallest index. The result depends on the geometry and
//     the unoriented faces only, not on the input's winding, vertex order or face order.
// Nested closed shells (a hollow part's inner wall) are each turned outward too: the inside
// of a cavity is not detected.
#pragma once

#include <cstddef>

#include "capgrasp/geometry/mesh.h"

namespace capgrasp {

struct RepairOptions {
  // Welding distance as a fraction of the bounding-box diagonal (1e-6: 0.3 um on a 30 cm
  // object; float coordinates resolve about 6e-8 of the extent). 0 welds exact copies only.
  double weld_tolerance = 1e-6;
};

// What RepairMesh did to one mesh (stored per model, schema/004_mesh_repair.sql).
struct RepairStats {
  std::size_t input_vertices = 0;
  std::size_t input_triangles = 0;
  double weld_tolerance_m = 0;                 // the absolute welding distance used
  std::size_t vertices_welded = 0;             // used input vertices merged into another
  std::size_t unused_vertices = 0;             // input vertices no face used (dropped)
  std::size_t degenerate_faces = 0;            // dropped: repeated vertex or zero area
  std::size_t duplicate_faces = 0;             // dropped: same three vertices as a kept face
  std::size_t faces_flipped = 0;               // kept faces whose winding was reversed
  std::size_t components = 0;                  // connected across manifold edges
  std::size_t closed_components = 0;           // no boundary, non-manifold or conflicting edge
  std::size_t components_reversed = 0;         // consistent but turned as a whole (wound inward)
  std::size_t components_made_consistent = 0;  // had faces of both windings
  std::size_t boundary_edges = 0;              // edges of one face
  std::size_t boundary_loops = 0;              // connected chains of boundary edges
  std::size_t non_manifold_edges = 0;          // edges of three or more faces
  std::size_t conflicting_edges = 0;           // manifold edges left inconsistent
  double seconds = 0;                          // wall time of the repair

  // Every component closed: the signs of the normals can be trusted.
  bool closed() const { return components > 0 && closed_components == components; }
};

// Repairs `mesh` as described above; `stats` (optional) receives what was done. Throws
// Error(kInvalidInput) when no face survives.
Mesh RepairMesh(const Mesh& mesh, const RepairOptions& options = {}, RepairStats* stats = nullptr);

// The same mesh with every face's winding reversed (tests and evaluations of winding blindness).
Mesh FaceReversed(const Mesh& mesh);

}  // namespace capgrasp
