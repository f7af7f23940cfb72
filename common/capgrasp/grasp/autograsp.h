// Static grasp analysis ("auto-grasp", shared/reference/grasp-quality.md): put the hand at a
// pre-grasp (palm pose in the object frame, DOF values with the fingers open), reject it when a
// link touches or crosses the object's surface, close every `closes` DOF until each of its links
// touches the object or its joints reach their limits, then collect the contacts and evaluate
// the Ferrari-Canny epsilon.
//
// Closing is by conservative advancement rather than fixed 0.01 rad steps: from the exact
// link-object distance d and an upper bound s on how fast any point of the link moves per unit
// of DOF motion (sum over the moving joints of |ratio| times the joint axis point's largest
// distance to the link, along the chain), the DOF may advance d / s without any point crossing
// the surface, so a finger never tunnels through a thin wall and stops within stop_distance of
// the surface, never inside it. Within 2 mm of the surface a bolder step from the speed of the
// link's closest point (at most 3x the safe one) is tried and kept unless the link then
// overlaps the object. About 10-20 steps per finger.
// Stopping rules (per DOF, each DOF independently: links of different fingers never touch each
// other here, self-collision is not modelled): a link that touches freezes the DOF's joints on
// its chain and below it; with breakaway (Barrett TorqueSwitch) a touching link above the
// breakaway joints (the proximal) freezes only its own joints and the breakaway joints (the
// distal) keep closing at their ratio until they touch or the DOF reaches its limit. Joints of
// the same DOF on other branches (the parallel-jaw's two fingers) keep moving: the static model
// of a gripper that centres itself on the object.
// Each link stops with a gap of stop_distance / 2 .. stop_distance. Contacts: every object
// triangle within contact_tolerance of a link gives the closest point on it, its normal the
// direction of the closest pair from the link to the object (normal to whichever surface is
// touched, into the object whatever the mesh's orientation; the triangle's inward normal when
// the gap is below 1 micron), and the link; points of one link closer than merge_distance merge
// into one (normals averaged).
//
// GraspObject and GraspSimulator are immutable after construction and safe to share between
// threads; each Run is independent. The simulator keeps references to the hand and the object,
// which must outlive it. Units: SI.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "capgrasp/geometry/mesh.h"
#include "capgrasp/grasp/collision.h"
#include "capgrasp/grasp/wrench_space.h"
#include "capgrasp/hand/hand_model.h"

namespace capgrasp {

// The object being grasped: its surface for collision, its centre of mass and torque radius.
class GraspObject {
 public:
  // Centre of mass and torque radius (largest vertex distance from it) from ComputeMeshStats.
  explicit GraspObject(const Mesh& mesh);

  const MeshCollider& collider() const { return collider_; }
  const Eigen::Vector3d& center_of_mass() const { return center_of_mass_; }
  double torque_radius() const { return torque_radius_; }
  const Mesh& mesh() const { return mesh_; }
  // OutwardNormalSign of the mesh: +1 or -1 when closed (outward = sign x triangle normal), 0
  // when open or non-manifold: the winding is not trusted, and a contact normal taken from a
  // triangle (no gap to measure) is turned toward the centre of mass instead.
  int normal_sign() const { return normal_sign_; }

 private:
  Mesh mesh_;
  MeshCollider collider_;
  int normal_sign_ = 0;
  Eigen::Vector3d center_of_mass_;
  double torque_radius_ = 0.0;
};

struct AutoGraspOptions {
  // A link closer than this to the object counts as touching and stops (m).
  double stop_distance = 1e-4;
  // Contacts: object surface points within this distance of a link (m); >= stop_distance.
  double contact_tolerance = 2e-4;
  // Contacts of one link closer than this merge into one (m); >= 0.
  double merge_distance = 3e-3;
  // Safety cap on conservative-advancement steps per DOF (a finger sliding along a surface at
  // a small gap advances slowly); when hit, the DOF stops where it is.
  int max_steps_per_dof = 400;
  // Friction and cone linearisation for the quality (mu is the release's friction). By default
  // epsilon only, by the expanding polytope (about 0.2 ms for 8 contacts); compute_volume = true
  // builds qhull's whole hull for the volume too (10-50 ms), as the planner does for the grasps
  // it keeps.
  WrenchSpaceOptions quality{.compute_volume = false};
  // false: contacts only, AutoGraspResult::quality left empty.
  bool evaluate_quality = true;

  // Throws Error(kInvalidInput) naming the first bad field and its value.
  void Validate() const;
};

struct HandContact {
  GraspContact contact;  // point on the object surface, inward normal (object frame)
  int link = -1;         // index into HandModel::links()
};

struct AutoGraspResult {
  bool pregrasp_collides = false;  // rejected: nothing below is filled in
  Eigen::VectorXd final_dofs;      // DOF values when every DOF stopped (SI, hand DOF order)
  Eigen::VectorXd final_joints;  // joint values then (HandModel::joints() order): the pose to draw
  // Per DOF: the DOF value at which breakaway froze the non-breakaway joints, so that
  // HandModel::JointValues(final_dofs, breakaway_at) equals final_joints for hands whose
  // fingers have one DOF each (the Barrett).
  std::vector<std::optional<double>> breakaway_at;
  std::vector<HandContact> contacts;  // after merging
  GraspQuality quality;
  int steps = 0;  // conservative-advancement steps over all DOFs
};

class GraspSimulator {
 public:
  // Throws Error(kInvalidInput) for bad options or a hand with mesh collision shapes.
  GraspSimulator(const HandModel& hand, const GraspObject& object, const AutoGraspOptions& options);

  // The static analysis from a pre-grasp (DOF values checked against the limits).
  AutoGraspResult Run(const Eigen::Isometry3d& palm_pose,
                      const Eigen::VectorXd& pregrasp_dofs) const;

  // Collision primitives of every link (or of the links with `link_mask[l]`) in the object
  // frame at the given joint values; first index of each link's run in *link_begin when given.
  void Primitives(const Eigen::Isometry3d& palm_pose,
                  const Eigen::VectorXd& joint_values,
                  std::vector<Primitive>* out,
                  std::vector<int>* primitive_link) const;
  // Distance of the whole hand to the object at the given DOF values: exact when below
  // 2 mm, else a lower bound (from each link's hull box and the BVH's leaf boxes); infinity
  // when not below max_distance. For conservative advancement.
  double Clearance(const Eigen::Isometry3d& palm_pose,
                   const Eigen::VectorXd& dofs,
                   double max_distance = std::numeric_limits<double>::infinity()) const;

  const HandModel& hand() const { return hand_; }
  const GraspObject& object() const { return object_; }
  const AutoGraspOptions& options() const { return options_; }

 private:
  void CloseDof(int dof,
                const Eigen::Isometry3d& palm_pose,
                Eigen::VectorXd& dofs,
                Eigen::VectorXd& joints,
                std::optional<double>& breakaway_at,
                int& steps) const;
  // The link's distance to the object below max_distance (else infinity): a lower bound
  // from the link's hull box when that is farther than kRefineDistance, else exact over its
  // primitives (then *closest_on_link is the link's closest point, else NaN).
  double LinkDistance(int link,
                      const Eigen::Isometry3d& link_to_object,
                      double max_distance,
                      std::vector<Primitive>& scratch,
                      Eigen::Vector3d* closest_on_link = nullptr) const;
  std::vector<HandContact> Contacts(const Eigen::Isometry3d& palm_pose,
                                    const Eigen::VectorXd& joints) const;

  const HandModel& hand_;
  const GraspObject& object_;
  AutoGraspOptions options_;
  std::vector<int> parent_joint_;        // per link: the joint whose child it is, or -1
  std::vector<std::vector<int>> chain_;  // per link: joints from the palm down to it
  std::vector<std::vector<int>> below_;  // per link: joints on its chain or below it
  std::vector<std::optional<Eigen::AlignedBox3d>> hulls_;  // per link: bounds of its shapes
  static constexpr double kRefineDistance = 2e-3;  // m: hull distances below this are refined
  static constexpr double kMinGap = 1e-6;          // m: shorter closest-pair gaps give no direction
};

}  // namespace capgrasp
