-- capgrasp release file, schema version 1: release metadata, models and their meshes,
-- model instances (model x scale), the 60 depth views per model, and rejected inputs.
-- Units are SI and named in column names (_m, _m2, _m3, _kg). Stored enums are never
-- renumbered. Matrices and images are BLOBs with explicit shape columns.

-- One row: who built this release, with which parameters, from which sources.
CREATE TABLE release (
  id              INTEGER PRIMARY KEY CHECK (id = 1),
  builder_version TEXT NOT NULL,
  created_at      TEXT NOT NULL,   -- ISO 8601 UTC
  updated_at      TEXT NOT NULL,
  parameters_json TEXT NOT NULL,   -- every parameter that changes the content of the release
  sources_json    TEXT NOT NULL    -- the --input paths, in order
);

-- One row per accepted input mesh. Statistics are of the mesh at scale 1.0, in metres,
-- in the source file's own frame.
CREATE TABLE models (
  model_id              INTEGER PRIMARY KEY,
  name                  TEXT NOT NULL,
  class                 TEXT,             -- from a .cla file or the manifest; NULL if unknown
  source_path           TEXT NOT NULL UNIQUE,
  units                 TEXT NOT NULL,    -- m, cm, mm, in, unitless (of the source file)
  metres_per_unit       REAL NOT NULL,    -- factor applied to source coordinates at ingest
  mass_kg               REAL,
  num_vertices          INTEGER NOT NULL,
  num_triangles         INTEGER NOT NULL,
  surface_area_m2       REAL NOT NULL,
  volume_m3             REAL NOT NULL,
  closed                INTEGER NOT NULL CHECK (closed IN (0, 1)),
  com_solid             INTEGER NOT NULL CHECK (com_solid IN (0, 1)),
  com_x_m REAL NOT NULL, com_y_m REAL NOT NULL, com_z_m REAL NOT NULL,
  aabb_min_x_m REAL NOT NULL, aabb_min_y_m REAL NOT NULL, aabb_min_z_m REAL NOT NULL,
  aabb_max_x_m REAL NOT NULL, aabb_max_y_m REAL NOT NULL, aabb_max_z_m REAL NOT NULL,
  obb_center_x_m REAL NOT NULL, obb_center_y_m REAL NOT NULL, obb_center_z_m REAL NOT NULL,
  obb_axes              BLOB NOT NULL,    -- 9 float64, column-major 3x3, columns = axes
  obb_size_x_m REAL NOT NULL, obb_size_y_m REAL NOT NULL, obb_size_z_m REAL NOT NULL,
  sphere_center_x_m REAL NOT NULL, sphere_center_y_m REAL NOT NULL, sphere_center_z_m REAL NOT NULL,
  sphere_radius_m       REAL NOT NULL,
  max_vertex_distance_m REAL NOT NULL,    -- from the centre of mass (grasp torque radius)
  ingested_at           TEXT NOT NULL
);
CREATE INDEX models_class ON models(class);

-- The mesh itself (scale 1.0, metres), so later stages and the server need no source files.
CREATE TABLE meshes (
  model_id      INTEGER PRIMARY KEY REFERENCES models(model_id) ON DELETE CASCADE,
  num_vertices  INTEGER NOT NULL,
  num_triangles INTEGER NOT NULL,
  vertices      BLOB NOT NULL,   -- num_vertices x 3 float32, little-endian, metres
  triangles     BLOB NOT NULL    -- num_triangles x 3 int32, little-endian
);

-- Each model at each planning scale.
CREATE TABLE model_instances (
  instance_id     INTEGER PRIMARY KEY,
  model_id        INTEGER NOT NULL REFERENCES models(model_id) ON DELETE CASCADE,
  scale           REAL NOT NULL,
  sphere_radius_m REAL NOT NULL,     -- bounding-sphere radius at this scale
  UNIQUE (model_id, scale)
);

-- The 60 view directions (vertices of a truncated icosahedron), shared by every model.
CREATE TABLE viewpoints (
  view_index INTEGER PRIMARY KEY CHECK (view_index BETWEEN 0 AND 59),
  x REAL NOT NULL, y REAL NOT NULL, z REAL NOT NULL
);

-- One row per rendered depth view. The camera sits at centre + direction * camera_distance_m
-- looking at the bounding-sphere centre; image_png is the 8-bit view used for features
-- (depth normalised over [camera_distance - R, camera_distance + R], near bright, background 0).
CREATE TABLE views (
  model_id          INTEGER NOT NULL REFERENCES models(model_id) ON DELETE CASCADE,
  view_index        INTEGER NOT NULL REFERENCES viewpoints(view_index),
  dir_x REAL NOT NULL, dir_y REAL NOT NULL, dir_z REAL NOT NULL,
  width             INTEGER NOT NULL,
  height            INTEGER NOT NULL,
  camera_distance_m REAL NOT NULL,
  fov_rad           REAL NOT NULL,     -- full field of view, square image
  depth_min_m       REAL,              -- nearest and farthest object depth; NULL if no pixel
  depth_max_m       REAL,
  pixels            INTEGER NOT NULL,  -- silhouette pixel count
  image_png         BLOB NOT NULL,
  PRIMARY KEY (model_id, view_index)
) WITHOUT ROWID;

-- Inputs that were rejected, with the reason; a rerun does not retry them.
CREATE TABLE rejects (
  source_path TEXT PRIMARY KEY,
  name        TEXT NOT NULL,
  stage       TEXT NOT NULL,
  reason      TEXT NOT NULL,
  rejected_at TEXT NOT NULL
);

-- Which stage is done for which model (resume: a stage skips the models listed here).
CREATE TABLE model_stages (
  model_id    INTEGER NOT NULL REFERENCES models(model_id) ON DELETE CASCADE,
  stage       TEXT NOT NULL,
  finished_at TEXT NOT NULL,
  seconds     REAL NOT NULL,
  PRIMARY KEY (model_id, stage)
) WITHOUT ROWID;
