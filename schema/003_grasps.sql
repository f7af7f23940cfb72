-- capgrasp release file, schema version 3: the grasps planned for each model instance (model x
-- scale) by the "grasps" stage: up to N distinct force-closure grasps of one hand (the hand's
-- name, the friction coefficient mu and the planner's settings are release parameters, in
-- release.parameters_json under "grasps"). Blobs are little-endian float64 / int32 with their
-- counts in columns; states are ClosureState values (never renumbered).

-- One planned grasp. The palm pose maps the hand's palm frame into the instance's frame: the
-- model's stored mesh (metres) scaled by model_instances.scale about its origin.
CREATE TABLE grasps (
  instance_id   INTEGER NOT NULL REFERENCES model_instances(instance_id) ON DELETE CASCADE,
  rank          INTEGER NOT NULL CHECK (rank >= 0),   -- 0 = largest epsilon
  palm_pose     BLOB NOT NULL,   -- 7 float64: translation x, y, z (m), quaternion w, x, y, z
  num_dofs      INTEGER NOT NULL CHECK (num_dofs >= 1),    -- D, the hand's DOFs
  num_joints    INTEGER NOT NULL CHECK (num_joints >= 1),  -- J, the hand's joints
  pregrasp_dofs BLOB NOT NULL,   -- D float64, SI (rad or m), hand DOF order: fingers open
  final_dofs    BLOB NOT NULL,   -- D float64: where each DOF stopped
  final_joints  BLOB NOT NULL,   -- J float64, hand joint order: the closed hand (breakaway included)
  breakaway_at  BLOB NOT NULL,   -- D float64: DOF value where breakaway froze the proximal; NaN = none
  state         INTEGER NOT NULL CHECK (state BETWEEN 0 AND 3),  -- 0 no contacts, 1 degenerate,
                                                                 -- 2 not closed, 3 closed
  epsilon       REAL NOT NULL CHECK (epsilon >= 0),  -- Ferrari-Canny L1, torques / torque radius
  volume        REAL NOT NULL CHECK (volume >= 0),   -- 6-D volume of the grasp wrench space
  num_contacts  INTEGER NOT NULL CHECK (num_contacts >= 0),  -- C
  contacts      BLOB NOT NULL,   -- C x 6 float64: point (m, instance frame), inward unit normal
  contact_links BLOB NOT NULL,   -- C int32: index of the touching link in the hand file
  PRIMARY KEY (instance_id, rank)
) WITHOUT ROWID;
