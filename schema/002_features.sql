-- capgrasp release file, schema version 2: the shape-matching descriptor of the seed paper
-- (section II): SIFT features of each depth view, the visual codebook, and each view's binary
-- bag of codewords. Caps and CapSets are not stored: they are ORs of the view bags, built at
-- load time. Blobs are little-endian with explicit shape columns; names are never reused.

-- SIFT features of one depth view (views.image_png), written by the "features" stage.
CREATE TABLE view_features (
  model_id      INTEGER NOT NULL,
  view_index    INTEGER NOT NULL,
  count         INTEGER NOT NULL CHECK (count >= 0),   -- number of features N
  dims          INTEGER NOT NULL CHECK (dims = 128),   -- descriptor length
  keypoints     BLOB NOT NULL,   -- N x 4 float32: x_px, y_px, size_px (diameter), angle_deg
  descriptors   BLOB NOT NULL,   -- N x dims uint8 (OpenCV SIFT values, 512 x normalised, <= 255)
  PRIMARY KEY (model_id, view_index),
  FOREIGN KEY (model_id, view_index) REFERENCES views(model_id, view_index) ON DELETE CASCADE
) WITHOUT ROWID;

-- One row: the codebook every bag of this release was quantised with. Rebuilding it clears
-- view_bags and their "bags" stage marks (the bags depend on it).
CREATE TABLE codebook (
  id                INTEGER PRIMARY KEY CHECK (id = 1),
  method            TEXT NOT NULL CHECK (method IN ('affinity_propagation', 'kmeans')),
  parameters_json   TEXT NOT NULL,   -- CodebookOptions: target words, knn, damping, seed, ...
  words             INTEGER NOT NULL CHECK (words >= 1),   -- K
  dims              INTEGER NOT NULL CHECK (dims >= 1),    -- 128
  vectors           BLOB NOT NULL,   -- K x dims float32, row-major: the cluster means
  training_features INTEGER NOT NULL,
  iterations        INTEGER NOT NULL,  -- AP: of the chosen preference run; k-means: Lloyd
  converged         INTEGER NOT NULL CHECK (converged IN (0, 1)),
  preference        REAL,              -- AP self-similarity (-squared distance); NULL for k-means
  preference_runs   INTEGER,           -- AP runs of the preference search; NULL for k-means
  knn_seconds       REAL,              -- AP: exact neighbour search; NULL for k-means
  seconds           REAL NOT NULL,     -- whole build
  built_at          TEXT NOT NULL      -- ISO 8601 UTC
);

-- The binary bag of one view: which codewords its features quantise to (presence, not
-- counts), written by the "bags" stage.
CREATE TABLE view_bags (
  model_id      INTEGER NOT NULL,
  view_index    INTEGER NOT NULL,
  num_bits      INTEGER NOT NULL CHECK (num_bits >= 1),  -- codebook size K
  present       INTEGER NOT NULL CHECK (present >= 0),   -- number of codewords present
  bits          BLOB NOT NULL,   -- ceil(K / 64) uint64: bit w % 64 of word w / 64 = codeword w
  PRIMARY KEY (model_id, view_index),
  FOREIGN KEY (model_id, view_index) REFERENCES views(model_id, view_index) ON DELETE CASCADE
) WITHOUT ROWID;
