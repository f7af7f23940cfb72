#include "capgrasp/serve/viewer_data.h"

#include <algorithm>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <stdexcept>

#include "capgrasp/grasp/wrench_space.h"
#include "capgrasp/hand/hand_geometry.h"
#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/serve/depth_sidecar.h"
#include "capgrasp/serve/gltf.h"
#include "capgrasp/serve/response.h"
#include "capgrasp/views/camera.h"
#include "capgrasp/views/contact_sheet.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/sensor.h"

namespace capgrasp::serve {
namespace {

using Json = nlohmann::json;

constexpr std::size_t kMaxScanPoints = 20000;
constexpr int kClosedState = static_cast<int>(ClosureState::kClosed);  // as crosstests stores it

Json Vec(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

Json Matrix(const Eigen::Isometry3d& pose) {
  Json m = Json::array();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m.push_back(pose.matrix()(r, c));
  return m;
}

Json ContactsJson(const std::vector<HandContact>& contacts, const Eigen::Isometry3d& to_frame) {
  Json out = Json::array();
  for (const HandContact& c : contacts)
    out.push_back({{"position_m", Vec(to_frame * c.contact.point)},
                   {"normal", Vec((to_frame.linear() * c.contact.normal).normalized())},
                   {"link", c.link}});
  return out;
}

const store::StoredGrasp* FindGrasp(const plan::PreparedModel& model,
                                    std::int64_t instance_id,
                                    int rank) {
  for (const plan::PreparedInstance& inst : model.instances)
    if (inst.info.instance_id == instance_id)
      for (const store::StoredGrasp& g : inst.grasps)
        if (g.rank == rank) return &g;
  return nullptr;
}

std::string Encode(const cv::Mat& image, const std::string& what) {
  std::vector<unsigned char> bytes;
  if (!cv::imencode(".png", image, bytes)) ThrowInvalid("cannot encode " + what + " as PNG");
  return std::string(bytes.begin(), bytes.end());
}

}  // namespace

Json HandJson(const HandModel& hand) {
  Json links = Json::array(), joints = Json::array(), dofs = Json::array();
  for (std::size_t i = 0; i < hand.links().size(); ++i)
    links.push_back({{"index", i}, {"name", hand.links()[i].name}});
  for (const HandJoint& j : hand.joints())
    joints.push_back({{"name", j.name},
                      {"dof", j.dof},
                      {"parent_link", j.parent},
                      {"child_link", j.child},
                      {"min", std::isfinite(j.min) ? Json(j.min) : Json(nullptr)},
                      {"max", std::isfinite(j.max) ? Json(j.max) : Json(nullptr)}});
  for (const HandDof& d : hand.dofs())
    dofs.push_back({{"name", d.name}, {"min", d.min}, {"max", d.max}, {"closes", d.closes}});
  return {
      {"name", hand.name()},
      {"palm_link", hand.palm_link()},
      {"links", links},
      {"joints", joints},
      {"dofs", dofs},
      {"approach",
       {{"point_m", Vec(hand.approach().point)}, {"direction", Vec(hand.approach().direction)}}}};
}

std::string HandLinksGlb(const HandModel& hand) {
  const std::vector<Mesh> meshes = LinkMeshes(hand);
  std::vector<NamedMesh> named;
  for (std::size_t i = 0; i < meshes.size(); ++i)
    named.push_back({hand.links()[i].name, &meshes[i]});
  return MeshesToGlb(named);
}

Json LinkPosesJson(const HandModel& hand,
                   const Eigen::Isometry3d& palm,
                   const Eigen::VectorXd& joint_values) {
  Json out = Json::array();
  for (const Eigen::Isometry3d& link : hand.LinkPosesFromJoints(joint_values))
    out.push_back(Matrix(palm * link));
  return out;
}

void AddPlanDetail(Json& answer,
                   const plan::PlanResult& r,
                   const plan::GraspRelease& release,
                   plan::ModelCache& cache,
                   const PlanRequest::Include& include) {
  if (include.scan_points) {
    const std::size_t n = r.scan_points.size();
    const std::size_t step = std::max<std::size_t>(1, (n + kMaxScanPoints - 1) / kMaxScanPoints);
    Json pts = Json::array();
    for (std::size_t i = 0; i < n; i += step)
      for (int k = 0; k < 3; ++k) pts.push_back(r.scan_points[i][k]);
    answer["scan"]["points_m"] = std::move(pts);
  }
  const HandModel& hand = release.hand();
  for (std::size_t i = 0; i < r.grasps.size(); ++i) {
    const plan::RankedGrasp& g = r.grasps[i];
    Json& out = answer.at("grasps").at(i);
    if (include.hand)
      out["hand"] = {{"pre", LinkPosesJson(hand, g.pregrasp_world, g.pregrasp_joints)},
                     {"final", LinkPosesJson(hand, g.palm_world, g.final_joints)}};
    if (include.contacts) {
      const plan::Neighbour& n = r.neighbours.at(g.neighbour);
      // A grasp planned on the scan's hull (model_id -1) keeps no stored contacts.
      const auto model = n.model_id >= 0 ? cache.Get(n.model_id) : nullptr;
      const store::StoredGrasp* stored =
          model ? FindGrasp(*model, n.instance_id, g.grasp_rank) : nullptr;
      out["contacts"] =
          stored ? ContactsJson(stored->grasp.result.contacts, n.instance_from_world.inverse())
                 : Json::array();
    }
  }
}

void AddStoredGraspDetail(
    Json& out, const store::StoredGrasp& g, const HandModel& hand, bool hand_poses, bool contacts) {
  const PlannedGrasp& p = g.grasp;
  if (hand_poses)
    out["hand"] = {{"pre", LinkPosesJson(hand, p.palm_pose, hand.JointValues(p.pregrasp_dofs))},
                   {"final", LinkPosesJson(hand, p.palm_pose, p.result.final_joints)}};
  if (contacts)
    out["contact_points"] = ContactsJson(p.result.contacts, Eigen::Isometry3d::Identity());
}

std::string ModelMeshGlb(const plan::GraspRelease& release, std::int64_t model_id) {
  const plan::ModelInfo* m = release.FindModel(model_id);
  if (!m) throw std::out_of_range("model " + std::to_string(model_id));
  const Mesh mesh = release.reader().LoadMesh(model_id);
  const NamedMesh named[] = {{m->name, &mesh}};
  return MeshesToGlb(named);
}

std::string ViewPng(const plan::GraspRelease& release, std::int64_t model_id, int view) {
  const auto images = release.reader().LoadViewImages(model_id);
  if (view < 0 || view >= static_cast<int>(images.size()) || images[view].empty())
    throw std::out_of_range("view " + std::to_string(view) + " of model " +
                            std::to_string(model_id));
  return std::string(images[view].begin(), images[view].end());
}

std::string ContactSheetPng(const plan::GraspRelease& release, std::int64_t model_id) {
  const auto images = release.reader().LoadViewImages(model_id);
  std::vector<ModelView> views;
  for (std::size_t i = 0; i < images.size(); ++i) {
    if (images[i].empty()) continue;
    ModelView v;
    v.index = static_cast<int>(i);
    v.image8 = cv::imdecode(images[i], cv::IMREAD_GRAYSCALE);
    if (v.image8.empty())
      ThrowInvalid("model " + std::to_string(model_id) + ": view " + std::to_string(i) +
                   " is not a readable PNG");
    views.push_back(std::move(v));
  }
  if (views.empty()) throw std::out_of_range("view images of model " + std::to_string(model_id));
  return Encode(MakeContactSheet(views), "the contact sheet");
}

Json ViewsJson(const plan::ModelInfo& m) {
  Json views = Json::array();
  for (std::size_t i = 0; i < m.view_directions.size(); ++i)
    views.push_back({{"view", i}, {"direction", Vec(m.view_directions[i])}});
  return {{"model_id", m.model_id}, {"views", views}};
}

Json NeighboursJson(const plan::GraspRelease& release, std::int64_t model_id, int limit) {
  if (!release.FindModel(model_id)) throw std::out_of_range("model " + std::to_string(model_id));
  std::map<std::int64_t, std::int64_t> model_of_instance;
  for (const plan::ModelInfo& m : release.models())
    for (const plan::InstanceInfo& i : m.instances) model_of_instance[i.instance_id] = m.model_id;
  std::vector<store::NeighbourRecord> stored = release.reader().LoadNeighbours(model_id);
  if (static_cast<int>(stored.size()) > limit) stored.resize(limit);
  Json neighbours = Json::array();
  std::vector<std::int64_t> ids = {model_id};
  for (const store::NeighbourRecord& n : stored) {
    const plan::ModelInfo* o = release.FindModel(n.neighbour_id);
    neighbours.push_back(
        {{"rank", n.rank},
         {"model_id", n.neighbour_id},
         {"model", o ? Json(o->name) : Json(nullptr)},
         {"class", o && !o->class_name.empty() ? Json(o->class_name) : Json(nullptr)},
         {"distance", n.distance},
         {"alignment", PoseJson(n.transform)},
         {"residual_m", n.residual_m},
         {"inlier_share", n.inlier_fraction}});
    ids.push_back(n.neighbour_id);
  }
  std::map<std::int64_t, std::size_t> column;
  for (std::size_t i = 0; i < ids.size(); ++i) column.emplace(ids[i], i);
  const std::size_t n = ids.size();
  std::vector<std::vector<int>> closed(n, std::vector<int>(n, 0)), tested = closed;
  for (std::size_t r = 0; r < n; ++r)
    for (const store::CrossTestRecord& t : release.reader().LoadCrossTests(ids[r])) {
      const auto target = model_of_instance.find(t.target_instance_id);
      if (target == model_of_instance.end()) continue;
      const auto c = column.find(target->second);
      if (c == column.end()) continue;
      ++tested[r][c->second];
      if (t.state == kClosedState) ++closed[r][c->second];
    }
  return {{"model_id", model_id},
          {"neighbours", neighbours},
          {"matrix", {{"models", ids}, {"closed", closed}, {"tested", tested}}}};
}

Json DemoScanJson(const plan::GraspRelease& release,
                  std::int64_t model_id,
                  const DemoScanOptions& options) {
  const plan::ModelInfo* m = release.FindModel(model_id);
  if (!m) throw std::out_of_range("model " + std::to_string(model_id));
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> normal(0, 1);
  const Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = q.normalized().toRotationMatrix();
  Mesh posed = release.reader().LoadMesh(model_id);
  posed.Transform(Eigen::Affine3d(pose.matrix()));
  const EmbreeScene scene(posed);
  const Eigen::Vector3d target = pose * m->stats.sphere_center;
  const Eigen::Vector3d centre =
      Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
  const std::vector<Eigen::Vector3d> dirs = options.omega == SolidAngle::k0
                                                ? std::vector<Eigen::Vector3d>{centre}
                                                : RingCameraDirections(centre, options.omega);
  const double distance = std::max(0.5, 4 * m->stats.sphere_radius_m);
  const PinholeIntrinsics in;  // 640 x 480, f = 525 px
  Json images = Json::array();
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    const Eigen::Isometry3d camera = LookAt(target + distance * dirs[i], target);
    SensorNoise noise;
    noise.enabled = options.noise;
    noise.seed = options.seed * 16 + i;
    const cv::Mat depth = RenderSensorView(scene, in, camera, noise, 1);
    Json image = RequestImageJson(in, camera);
    image["data"] = EncodeBase64(Encode(depth, "a demo frame"));
    images.push_back(image);
  }
  return {{"model_id", model_id},
          {"model", m->name},
          {"class", m->class_name.empty() ? Json(nullptr) : Json(m->class_name)},
          {"omega", std::string(SolidAngleName(options.omega))},
          {"seed", options.seed},
          {"object_pose", PoseJson(pose)},
          {"request",
           {{"k", 3},
            {"top_n", 10},
            {"include", Json::array({"scan_points", "hand", "contacts"})},
            {"images", images}}}};
}

}  // namespace capgrasp::serve
