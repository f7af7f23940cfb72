// A picture of a grasp-plan answer (what capgrasp-query writes): one tile per best grasp, each
// the source neighbour's mesh carried into the scan's frame by its alignment (grey), the hand
// closed at the grasp (views/grasp_render.h colours) and the scan points (red), seen from the
// side of the approach. Pure function of its inputs: thread-safe.
#pragma once

#include <Eigen/Core>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <vector>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/hand/hand_model.h"

namespace capgrasp::serve {

// `answer`: a POST /v1/grasp-plans answer; `meshes`: model id -> its mesh at scale 1 (a model
// without one is drawn without its mesh); `scan_points`: world frame. Throws
// Error(kInvalidInput) for an answer without grasps.
cv::Mat PlanPicture(const nlohmann::json& answer,
                    const HandModel& hand,
                    const std::map<std::int64_t, std::shared_ptr<const Mesh>>& meshes,
                    const std::vector<Eigen::Vector3d>& scan_points,
                    int tiles = 3,
                    int tile_size = 480);

}  // namespace capgrasp::serve
