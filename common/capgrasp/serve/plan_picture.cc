#include "capgrasp/serve/plan_picture.h"

#include <opencv2/imgproc.hpp>

#include "capgrasp/util/error.h"
#include "capgrasp/views/grasp_render.h"
#include "capgrasp/views/shaded_render.h"

namespace capgrasp::serve {
namespace {

Eigen::Isometry3d PoseFrom(const nlohmann::json& j) {
  const auto& p = j.at("position_m");
  const auto& q = j.at("orientation_xyzw");
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() =
      Eigen::Quaterniond(
          q[3].get<double>(), q[0].get<double>(), q[1].get<double>(), q[2].get<double>())
          .normalized()
          .toRotationMatrix();
  pose.translation() = Eigen::Vector3d(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
  return pose;
}

}  // namespace

cv::Mat PlanPicture(const nlohmann::json& answer,
                    const HandModel& hand,
                    const std::map<std::int64_t, std::shared_ptr<const Mesh>>& meshes,
                    const std::vector<Eigen::Vector3d>& scan_points,
                    int tiles,
                    int tile_size) {
  if (!answer.contains("grasps") || answer["grasps"].empty())
    ThrowInvalid("plan picture: the answer has no grasps");
  const std::vector<Mesh> link_meshes = LinkMeshes(hand);
  std::vector<cv::Mat> images;
  for (const auto& g : answer["grasps"]) {
    if (static_cast<int>(images.size()) >= tiles) break;
    GraspDrawing drawing;
    drawing.palm_pose = PoseFrom(g.at("grasp_pose"));
    Eigen::VectorXd joints = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(hand.joints().size()));
    for (std::size_t i = 0; i < hand.joints().size(); ++i)
      joints[static_cast<Eigen::Index>(i)] =
          g.at("joints").at("final").value(hand.joints()[i].name, 0.0);
    drawing.joint_values = joints;
    drawing.dofs = Eigen::VectorXd::Zero(hand.num_dofs());
    for (int d = 0; d < hand.num_dofs(); ++d)
      drawing.dofs[d] = g.at("dofs").at("final").value(hand.dofs()[d].name, 0.0);
    const std::int64_t model = g.at("source").at("model_id").get<std::int64_t>();
    const double scale = g.at("source").at("scale").get<double>();
    for (const auto& n : answer.at("neighbours"))
      if (n.at("model_id") == model && n.at("scale") == scale)
        if (auto it = meshes.find(model); it != meshes.end()) {
          Mesh world = *it->second;
          world.Scale(scale);
          world.Transform(Eigen::Affine3d(PoseFrom(n.at("alignment")).matrix()));
          drawing.object = std::make_shared<const Mesh>(std::move(world));
        }
    GraspRenderOptions options;
    options.width = options.height = tile_size;
    GraspScene scene = MakeGraspScene(hand, link_meshes, drawing, options);
    for (const Eigen::Vector3d& p : scan_points)
      scene.scene.markers.push_back({p, {0.85, 0.1, 0.1}, 1.5, true});
    const double focal = 1.3 * tile_size;
    const PinholeIntrinsics in{.width = tile_size,
                               .height = tile_size,
                               .fx = focal,
                               .fy = focal,
                               .cx = (tile_size - 1) / 2.0,
                               .cy = (tile_size - 1) / 2.0};
    const Eigen::Vector3d from = DefaultGraspViewDirection(hand, drawing.palm_pose, options.up);
    const Eigen::Isometry3d camera = DefaultCamera(scene.scene, from, in, options.up, options.fill);
    cv::Mat tile = RenderShaded(scene.scene, in, camera, options.shade).bgr.clone();
    cv::putText(tile,
                "rank " + std::to_string(g.value("rank", 0)) + "  " +
                    g.at("source").value("model", std::string()),
                cv::Point(8, 22),
                cv::FONT_HERSHEY_SIMPLEX,
                0.55,
                cv::Scalar(20, 20, 20),
                1,
                cv::LINE_AA);
    images.push_back(tile);
  }
  cv::Mat out;
  cv::hconcat(images, out);
  return out;
}

}  // namespace capgrasp::serve
