// What the web viewer, or any other client, reads beside a grasp plan: the hand's description
// and its link poses, the optional detail of a plan answer (the request's "include": scan
// points, each grasp's link poses at the pre-grasp and the grasp, its contacts with their
// inward normals), a stored grasp's detail in its instance's frame, a model's view images and
// contact sheet, its stored neighbours with the cross-test matrix among them, and a demo scan
// of one of the release's own models as a request ready to post. Poses as 16 numbers
// row-major (4 x 4, metres) where a viewer multiplies them, else as response.h's PoseJson.
// Thread-safety: functions of an immutable release and the thread-safe model cache.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "capgrasp/plan/grasp_release.h"
#include "capgrasp/plan/pipeline.h"
#include "capgrasp/serve/request.h"

namespace capgrasp::serve {

// {name, palm_link, links: [{index, name}], joints: [{name, dof, min, max}], dofs: [{name,
// min, max, closes}], approach: {point_m, direction}}.
nlohmann::json HandJson(const HandModel& hand);
// The hand's links as GLB (serve/gltf.h), node i = link i in its own frame.
std::string HandLinksGlb(const HandModel& hand);
// Each link's pose (link frame -> the frame `palm` is in), 16 numbers row-major, by link index.
nlohmann::json LinkPosesJson(const HandModel& hand,
                             const Eigen::Isometry3d& palm,
                             const Eigen::VectorXd& joint_values);
// Adds what `include` asks for to a PlanResultJson answer: scan.points_m (x y z ... in the
// world, at most 20,000 points, evenly thinned), grasps[i].hand {pre, final} link poses in the
// world, grasps[i].contacts [{position_m, normal}] in the world (normal into the object).
void AddPlanDetail(nlohmann::json& answer,
                   const plan::PlanResult& result,
                   const plan::GraspRelease& release,
                   plan::ModelCache& cache,
                   const PlanRequest::Include& include);
// The same for one stored grasp JSON (StoredGraspJson) in its instance's frame: hand {pre,
// final} with the palm at the grasp pose, contacts.
void AddStoredGraspDetail(nlohmann::json& grasp_json,
                          const store::StoredGrasp& grasp,
                          const HandModel& hand,
                          bool hand_poses,
                          bool contacts);

// The model's mesh at scale 1 (metres, model frame) as GLB.
std::string ModelMeshGlb(const plan::GraspRelease& release, std::int64_t model_id);
// One 8-bit view PNG as stored; throws std::out_of_range ("view V of model M") when the
// release has no such view.
std::string ViewPng(const plan::GraspRelease& release, std::int64_t model_id, int view);
// The 60 views in a 10 x 6 contact sheet (views/contact_sheet.h), PNG; out_of_range when the
// model has no view images.
std::string ContactSheetPng(const plan::GraspRelease& release, std::int64_t model_id);
// {model_id, views: [{view, direction}]}.
nlohmann::json ViewsJson(const plan::ModelInfo& model);

// {model_id, neighbours: [{rank, model_id, model, class, distance, alignment (the neighbour's
// pose in the model's frame), residual_m, inlier_share}] (the nearest `limit`, stored by the
// release's neighbours stage; empty before it), matrix: {models: [ids: the model, then its
// neighbours], closed: [[...]], tested: [[...]]}: row r's grasps (every scale) cross-tested on
// column c's instances, from the stored cross-tests (tested 0 where none were run)}.
nlohmann::json NeighboursJson(const plan::GraspRelease& release, std::int64_t model_id, int limit);

struct DemoScanOptions {
  SolidAngle omega = SolidAngle::kPi;  // k0: one frame; kPi: the ring of 5 (capgrasp-eval's)
  std::uint64_t seed = 1;              // the object's pose and the cameras' direction
  bool noise = true;                   // the sensor model's noise and dropouts
};
// A scan of the model (scale 1) as a robot's camera would take it: the model turned into a
// seeded pose, 640 x 480 frames at f = 525 px from max(0.5 m, 4 radii). {model_id, model,
// class, omega, seed, object_pose (model frame -> world), request: a POST /v1/grasp-plans
// application/json body with base64 PNGs asking for every include}.
nlohmann::json DemoScanJson(const plan::GraspRelease& release,
                            std::int64_t model_id,
                            const DemoScanOptions& options);

}  // namespace capgrasp::serve
