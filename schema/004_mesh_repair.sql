-- capgrasp release file, schema version 4: what ingest's mesh repair (geometry/repair.h) did to
-- each model. The stored mesh (meshes) is the repaired one and the models' statistics are of
-- it: vertices welded, degenerate and duplicate faces dropped, every component consistently
-- wound, closed components outward (positive signed volume), open ones away from the mesh's
-- bounding-box centre. Counts are of the mesh as loaded (after the loader joined exact copies
-- of a vertex); one row per model ingested with this schema.
CREATE TABLE model_repairs (
  model_id                   INTEGER PRIMARY KEY REFERENCES models(model_id) ON DELETE CASCADE,
  input_vertices             INTEGER NOT NULL,  -- as loaded
  input_triangles            INTEGER NOT NULL,
  weld_tolerance_m           REAL NOT NULL,     -- 1e-6 x bounding-box diagonal, at scale 1.0
  vertices_welded            INTEGER NOT NULL,  -- used vertices merged into another
  unused_vertices            INTEGER NOT NULL,  -- vertices no face used (dropped)
  degenerate_faces           INTEGER NOT NULL,  -- dropped: a repeated vertex or zero area
  duplicate_faces            INTEGER NOT NULL,  -- dropped: the same three vertices as another
  faces_flipped              INTEGER NOT NULL,  -- kept faces whose winding was reversed
  components                 INTEGER NOT NULL,  -- faces connected across manifold edges
  closed_components          INTEGER NOT NULL,  -- no boundary, non-manifold or conflicting edge
  components_reversed        INTEGER NOT NULL,  -- consistent, turned as a whole (wound inward)
  components_made_consistent INTEGER NOT NULL,  -- had faces of both windings
  boundary_edges             INTEGER NOT NULL,  -- edges of one face
  boundary_loops             INTEGER NOT NULL,  -- connected chains of boundary edges
  non_manifold_edges         INTEGER NOT NULL,  -- edges of three or more faces
  conflicting_edges          INTEGER NOT NULL,  -- manifold edges left inconsistent (non-orientable)
  seconds                    REAL NOT NULL      -- wall time of the repair
);
