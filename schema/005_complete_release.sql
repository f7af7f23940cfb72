-- capgrasp release file, schema version 5: the complete release. Each model's nearest models
-- with their whole-model alignments ("neighbours" stage), every stored grasp tested on its
-- model's nearest neighbours ("crosstests" stage), the release's identity and timings, and SQL
-- views for the questions a user asks at the sqlite3 shell (schema/README.md shows them).
-- Poses are 7 float64 blobs as in grasps.palm_pose: translation x, y, z (m), quaternion w, x,
-- y, z. Crosstest states are ClosureState values plus 4 (never renumbered).

-- Release identity and reproduction: release_id is the SHA-256 (hex) of parameters_json and
-- inputs_json; inputs_json lists each input by canonical path with the SHA-256 and size of its
-- content; stage_timings_json sums each stage's wall seconds and models over the runs that
-- built the release; cores and jobs are of the machine and run that last updated it.
ALTER TABLE release ADD COLUMN release_id TEXT;
ALTER TABLE release ADD COLUMN inputs_json TEXT;
ALTER TABLE release ADD COLUMN stage_timings_json TEXT;
ALTER TABLE release ADD COLUMN cores INTEGER;
ALTER TABLE release ADD COLUMN jobs INTEGER;

-- Each model's nearest other models by the eq. 2 CapSet distance (release parameter
-- neighbours.omega_sr, 4 pi by default, with the distance option neighbours.distance),
-- nearest first, ties by model id; with the whole-model alignment of the neighbour onto the
-- model (the aligner's model-to-model path, both at scale 1.0).
CREATE TABLE neighbours (
  model_id        INTEGER NOT NULL REFERENCES models(model_id) ON DELETE CASCADE,
  rank            INTEGER NOT NULL CHECK (rank >= 0),          -- 0 = nearest
  neighbour_id    INTEGER NOT NULL REFERENCES models(model_id) ON DELETE CASCADE,
  distance        REAL NOT NULL CHECK (distance BETWEEN 0 AND 1),
  transform       BLOB NOT NULL,   -- 7 float64: neighbour's mesh frame -> model's mesh frame
  residual_m      REAL NOT NULL CHECK (residual_m >= 0),       -- ICP point-to-plane RMS
  inlier_fraction REAL NOT NULL CHECK (inlier_fraction BETWEEN 0 AND 1),
  PRIMARY KEY (model_id, rank),
  UNIQUE (model_id, neighbour_id),
  CHECK (neighbour_id <> model_id)
) WITHOUT ROWID;
CREATE INDEX neighbours_of ON neighbours(neighbour_id);

-- One stored grasp (instance_id, rank) of model i tested on one neighbour j of i: carried into
-- j's frame by the neighbour alignment, at the instance of j whose bounding radius is nearest
-- the grasp's instance radius, by approach-to-contact (the palm backed off
-- crosstests.backoff_m along its approach axis, moved in until the hand touches) and the static
-- analysis. state: 0 no contacts, 1 degenerate, 2 not closed, 3 closed (force closure),
-- 4 the hand collides where the test starts. direct_*: the same pre-grasp without approach
-- (the hand closed where the alignment put it), kept for comparison.
CREATE TABLE crosstests (
  instance_id        INTEGER NOT NULL,   -- the grasp's instance (of model i)
  rank               INTEGER NOT NULL,   -- the grasp's rank in its instance
  target_instance_id INTEGER NOT NULL REFERENCES model_instances(instance_id) ON DELETE CASCADE,
  neighbour_rank     INTEGER NOT NULL CHECK (neighbour_rank >= 0),  -- j's rank in i's list
  state              INTEGER NOT NULL CHECK (state BETWEEN 0 AND 4),
  epsilon            REAL NOT NULL CHECK (epsilon >= 0),  -- 0 unless state = 3
  num_contacts       INTEGER NOT NULL CHECK (num_contacts >= 0),
  approach_m         REAL NOT NULL CHECK (approach_m >= 0),  -- travel in from the backed-off pose
  direct_state       INTEGER NOT NULL CHECK (direct_state BETWEEN 0 AND 4),
  direct_epsilon     REAL NOT NULL CHECK (direct_epsilon >= 0),
  PRIMARY KEY (instance_id, rank, target_instance_id),
  FOREIGN KEY (instance_id, rank) REFERENCES grasps(instance_id, rank) ON DELETE CASCADE
) WITHOUT ROWID;
CREATE INDEX crosstests_target ON crosstests(target_instance_id);

-- Per stored grasp: neighbours tested, how many it closed on, and the mean epsilon there (the
-- seed paper's ranking key: closed count, then mean epsilon; grasps without tests are absent).
CREATE VIEW grasp_transfer AS
SELECT c.instance_id AS instance_id,
       c.rank AS rank,
       COUNT(*) AS tested,
       SUM(c.state = 3) AS closed_on,
       COALESCE(AVG(CASE WHEN c.state = 3 THEN c.epsilon END), 0) AS mean_epsilon,
       SUM(c.direct_state = 3) AS direct_closed_on
FROM crosstests c
GROUP BY c.instance_id, c.rank;

-- Every grasp with its model, scale, own quality and transfer score, best first per instance.
CREATE VIEW model_grasps AS
SELECT m.model_id, m.name, m.class, i.instance_id, i.scale, g.rank, g.epsilon, g.volume,
       g.num_contacts, COALESCE(t.tested, 0) AS tested, COALESCE(t.closed_on, 0) AS closed_on,
       COALESCE(t.mean_epsilon, 0) AS mean_epsilon
FROM grasps g
JOIN model_instances i ON i.instance_id = g.instance_id
JOIN models m ON m.model_id = i.model_id
LEFT JOIN grasp_transfer t ON t.instance_id = g.instance_id AND t.rank = g.rank;

-- Each model's neighbours by name, with the distance and the alignment's fit.
CREATE VIEW model_neighbours AS
SELECT n.model_id, m.name, m.class, n.rank, n.neighbour_id, o.name AS neighbour_name,
       o.class AS neighbour_class, n.distance, n.residual_m, n.inlier_fraction
FROM neighbours n
JOIN models m ON m.model_id = n.model_id
JOIN models o ON o.model_id = n.neighbour_id;

-- The cross-test matrix: per source model, source scale and target model, the tests run and
-- how many closed.
CREATE VIEW crosstest_matrix AS
SELECT si.model_id AS source_id, sm.name AS source_name, si.scale AS source_scale,
       ti.model_id AS target_id, tm.name AS target_name, ti.scale AS target_scale,
       COUNT(*) AS tests, SUM(c.state = 3) AS closed,
       COALESCE(AVG(CASE WHEN c.state = 3 THEN c.epsilon END), 0) AS mean_epsilon
FROM crosstests c
JOIN model_instances si ON si.instance_id = c.instance_id
JOIN models sm ON sm.model_id = si.model_id
JOIN model_instances ti ON ti.instance_id = c.target_instance_id
JOIN models tm ON tm.model_id = ti.model_id
GROUP BY c.instance_id, c.target_instance_id;
