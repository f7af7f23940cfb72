-- capgrasp release file, schema version 6: the fit priors of the hub correction ("priors"
-- stage). Each model of the release is scanned by the simulated sensor (the scan benchmark's
-- ring of cameras around each of its bounding-box face directions), its scans searched against
-- the release without it, and the search's top K verified (align/verify.h). A row sums the
-- verified scores (fit + bag weight x eq. 1 distance) that one candidate model got from one
-- scanned model's scans at one estimated solid angle. A query's candidate's prior is the mean
-- of its scores over the scans of all other models; the query server leaves a model's own
-- scans out when the query names it (exclude_model_id), as the evaluation does.
CREATE TABLE fit_priors (
  scan_model_id INTEGER NOT NULL REFERENCES models(model_id) ON DELETE CASCADE,
  omega         TEXT NOT NULL CHECK (omega IN ('0', 'pi/3', 'pi', '2pi', '4pi')),
  model_id      INTEGER NOT NULL REFERENCES models(model_id) ON DELETE CASCADE,
  scans         INTEGER NOT NULL CHECK (scans > 0),   -- verified scores summed
  score_sum     REAL NOT NULL,
  score_sum2    REAL NOT NULL CHECK (score_sum2 >= 0),  -- of the squared scores
  PRIMARY KEY (scan_model_id, omega, model_id),
  CHECK (model_id <> scan_model_id)
) WITHOUT ROWID;
CREATE INDEX fit_priors_of ON fit_priors(model_id);

-- Per model and solid angle: its prior over every scanned model's scans (the query server's
-- figure when no model is left out).
CREATE VIEW model_fit_priors AS
SELECT p.model_id, m.name, m.class, p.omega,
       SUM(p.scans) AS scans,
       SUM(p.score_sum) / SUM(p.scans) AS mean_score,
       sqrt(max(SUM(p.score_sum2) / SUM(p.scans) -
                (SUM(p.score_sum) / SUM(p.scans)) * (SUM(p.score_sum) / SUM(p.scans)), 0))
         AS stddev_score
FROM fit_priors p JOIN models m ON m.model_id = p.model_id
GROUP BY p.model_id, p.omega;
