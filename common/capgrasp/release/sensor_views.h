// Database views seen the way a scan is seen (BuildOptions::db_views, issue "a database that
// looks like the sensor"): for a model's stored view direction, a simulated depth camera (the
// scan benchmark's: 640 x 480, f = 525 px, 0.5-1.0 m from the bounding sphere's centre, the
// default structured-light sensor model) renders the model, and the frame goes through the
// query-cap function a scan's frames take (BuildQueryCap: object mask, the sphere of the
// visible points, canonical view, SIFT, the release's codebook). So query and database words
// come from one distribution. The noise and the distance are drawn from (model id, view index):
// a rebuild gives the same bags.
// Thread-safe: everything is per call (the scene and the quantiser are only read).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>

#include "capgrasp/features/bag.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/query/scan_cap.h"
#include "capgrasp/views/embree_scene.h"

namespace capgrasp::release {

// Which bags a release's views get (the bags stage).
enum class DbViews {
  kClean,   // the rendered views' own features (the seed paper's; the default)
  kSensor,  // the views seen by the simulated sensor, through the query-cap function
  kBoth,    // the two OR-ed
};

// "clean", "sensor" or "both".
std::string_view DbViewsName(DbViews views);
// Throws Error(kInvalidInput) naming `what` (a flag) and the accepted names.
DbViews ParseDbViews(std::string_view text, const std::string& what);

// The seed of view `view_index` of model `model_id` (noise and camera distance).
std::uint64_t SensorViewSeed(std::int64_t model_id, int view_index);

// The bag of one sensor-like view: the camera on `direction` (sphere centre -> camera, any
// length > 0) looking at `center` (the scene's bounding sphere: centre and radius in metres, at
// the size the scan benchmark scans the model, SensorScanRadiusM), through BuildQueryCap with
// `options` (the release's query options). An empty bag when the sensor sees nothing of the
// model (a thin part edge-on).
Bag SensorViewBag(const EmbreeScene& scene,
                  const Eigen::Vector3d& center,
                  double radius_m,
                  const Eigen::Vector3d& direction,
                  std::uint64_t seed,
                  const Quantiser& quantiser,
                  const QueryCapOptions& options);

}  // namespace capgrasp::release
