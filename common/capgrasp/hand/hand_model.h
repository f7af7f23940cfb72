// HandModel: a robot hand read from a JSON hand description (format: hands/README.md):
// links with masses and collision primitives, joints (revolute / prismatic, Denavit-Hartenberg
// or axis + origin) forming a tree rooted at the palm, actuated DOFs with linear couplings
// (joint = ratio * dof + offset), limits, efforts and breakaway, the approach direction, the
// friction material and optional eigengrasps. Forward kinematics maps DOF values to joint
// values to link poses in the palm frame.
//
// Units: SI everywhere in memory (metres, radians, kg, N m or N); the JSON states its units in
// the field names (a_mm, theta_deg, mass_kg, ...). A model is an immutable value once parsed:
// share it across threads freely. Parsing errors throw Error(kInvalidInput) whose message
// starts with the file (or source) name and the path of the offending field, e.g.
// "barrett.json: joints[2].dh: missing a_m or a_mm"; unreadable files throw Error(kIo).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "capgrasp/geometry/units.h"

namespace capgrasp {

enum class JointType { kRevolute, kPrismatic };
std::string_view JointTypeName(JointType type);  // "revolute", "prismatic"

// One collision primitive, placed by `pose` in its link's frame.
struct CollisionShape {
  enum class Kind { kBox, kCapsule, kSphere, kMesh };
  Kind kind = Kind::kBox;
  std::string name;                                        // optional, for messages
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // shape frame -> link frame
  Eigen::Vector3d size = Eigen::Vector3d::Zero();          // box: full side lengths (m), centred
  double radius = 0.0;                                     // capsule, sphere (m)
  double length = 0.0;  // capsule: distance between the hemisphere centres, along shape z (m)
  std::filesystem::path mesh_file;             // mesh: absolute path (checked to exist when parsed)
  LengthUnit mesh_units = LengthUnit::kMetre;  // mesh: units of the file's coordinates

  // Axis-aligned bounds of the primitive in the link frame (a mesh shape has none: empty).
  Eigen::AlignedBox3d BoundsInLink() const;
};

struct HandLink {
  std::string name;
  double mass = 0.0;  // kg
  std::vector<CollisionShape> collision;
  std::optional<Eigen::Vector3d> fingertip;  // a fingertip point in the link frame (m)
};

// Denavit-Hartenberg parameters (classic convention, the one GraspIt uses):
// child = Rz(theta + q) * Tz(d) * Tx(a) * Rx(alpha), q added to d instead for prismatic joints.
struct DhParameters {
  double theta = 0.0;  // rad
  double d = 0.0;      // m
  double a = 0.0;      // m
  double alpha = 0.0;  // rad
};

struct HandJoint {
  std::string name;
  JointType type = JointType::kRevolute;
  int parent = -1;  // link index
  int child = -1;   // link index; the child link's frame is this joint's output frame
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // fixed, in the parent frame
  std::optional<DhParameters> dh;                            // DH joint, or else ...
  Eigen::Vector3d axis =
      Eigen::Vector3d::UnitZ();  // ... motion along this unit axis (origin frame)
  int dof = 0;                   // coupling: value = ratio * dofs[dof] + offset
  double ratio = 1.0;            // joint SI units per DOF SI unit
  double offset = 0.0;           // rad or m
  double min = -std::numeric_limits<double>::infinity();  // joint-value limits (rad or m)
  double max = std::numeric_limits<double>::infinity();

  // Parent link frame -> child link frame at joint value `value`.
  Eigen::Isometry3d Transform(double value) const;
};

// Breakaway (Barrett "TorqueSwitch"): once the DOF's other joints are stopped by contact, the
// DOF keeps turning and only `joints` keep moving, at their coupling ratios.
struct Breakaway {
  std::vector<int> joints;  // joint indices, all coupled to this DOF
  double torque = 0.0;      // N m (or N): the effort at which the clutch slips
};

struct HandDof {
  std::string name;
  JointType type = JointType::kRevolute;  // unit of the value: rad or m
  double min = 0.0;
  double max = 0.0;
  double max_effort = 0.0;  // N m (revolute) or N (prismatic), applied to each driven joint
  bool closes = true;  // driven while closing the hand (false: set at the pre-grasp, e.g. spread)
  std::optional<Breakaway> breakaway;
};

// Postural synergies: dofs = origin + sum_i amplitude_i * directions[i] (SI units).
struct Eigengrasps {
  Eigen::VectorXd origin;
  std::vector<Eigen::VectorXd> directions;
};

struct Approach {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();       // palm frame (m)
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();  // unit, palm frame
};

struct Friction {
  std::string material;  // e.g. "plastic", "rubber" (informative; see barrett-hand.md)
  double mu = 0.5;       // Coulomb coefficient against objects (a release may override)
};

// A joint axis in the palm frame at given joint values (for dynamics and closing).
struct JointAxis {
  Eigen::Vector3d point;      // a point on the axis (m)
  Eigen::Vector3d direction;  // unit
};

class HandModel {
 public:
  // Parses a hand description. `source` names it in error messages; relative mesh paths are
  // resolved against `base_dir`.
  static HandModel Parse(std::string_view json_text,
                         std::string_view source,
                         const std::filesystem::path& base_dir);
  // Reads and parses a file (mesh paths relative to the file's directory).
  static HandModel Load(const std::filesystem::path& file);

  const std::string& name() const { return name_; }
  const std::vector<HandLink>& links() const { return links_; }
  const std::vector<HandJoint>& joints() const { return joints_; }  // parents before children
  const std::vector<HandDof>& dofs() const { return dofs_; }
  int num_dofs() const { return static_cast<int>(dofs_.size()); }
  int palm_link() const { return palm_; }  // its frame is the palm frame
  const Approach& approach() const { return approach_; }
  const Friction& friction() const { return friction_; }
  const std::optional<Eigengrasps>& eigengrasps() const { return eigengrasps_; }

  // Index by name, or -1.
  int FindLink(std::string_view name) const;
  int FindJoint(std::string_view name) const;
  int FindDof(std::string_view name) const;

  Eigen::VectorXd DofMin() const;
  Eigen::VectorXd DofMax() const;
  // Throws Error(kInvalidInput) naming the DOF when `dofs` has the wrong size, is not finite,
  // or lies outside the limits by more than `tolerance` (SI units).
  void CheckDofs(const Eigen::VectorXd& dofs, double tolerance = 1e-9) const;
  Eigen::VectorXd ClampDofs(const Eigen::VectorXd& dofs) const;

  // Joint values from DOF values through the couplings (checked with CheckDofs).
  Eigen::VectorXd JointValues(const Eigen::VectorXd& dofs) const;
  // The same with breakaway: for every DOF d with stopped_at[d] set, the joints of d outside
  // its breakaway set stay where they were at DOF value stopped_at[d]; the breakaway joints
  // follow dofs[d]. stopped_at is empty or has one entry per DOF.
  Eigen::VectorXd JointValues(const Eigen::VectorXd& dofs,
                              std::span<const std::optional<double>> stopped_at) const;

  // Link poses (link frame -> palm frame), one per link, from joint values (no limit check
  // beyond finiteness and size).
  std::vector<Eigen::Isometry3d> LinkPosesFromJoints(const Eigen::VectorXd& joint_values) const;
  // Forward kinematics: DOF values -> joint values -> link poses in the palm frame.
  std::vector<Eigen::Isometry3d> ForwardKinematics(const Eigen::VectorXd& dofs) const;
  // Every joint's motion axis in the palm frame.
  std::vector<JointAxis> JointAxes(const Eigen::VectorXd& joint_values) const;
  // (link index, fingertip in the palm frame) for every link that declares a fingertip.
  std::vector<std::pair<int, Eigen::Vector3d>> Fingertips(
      const std::vector<Eigen::Isometry3d>& link_poses) const;

  // Eigengrasp space (throws Error(kInvalidInput) when the hand has none or sizes differ).
  Eigen::VectorXd DofsFromEigengrasp(const Eigen::VectorXd& amplitudes) const;
  // Least-squares amplitudes of dofs - origin on the directions.
  Eigen::VectorXd EigengraspAmplitudes(const Eigen::VectorXd& dofs) const;

 private:
  HandModel() = default;
  friend class HandParser;

  std::string name_;
  std::vector<HandLink> links_;
  std::vector<HandJoint> joints_;
  std::vector<HandDof> dofs_;
  int palm_ = 0;
  Approach approach_;
  Friction friction_;
  std::optional<Eigengrasps> eigengrasps_;
};

// The directory holding the hand descriptions: $CAPGRASP_HANDS_DIR when set (Error(kIo) if it
// does not exist), else the compiled-in CAPGRASP_HANDS_DIR, else <source tree>/hands.
std::filesystem::path HandsDir();
// HandModel::Load(HandsDir() / (name + ".json")), e.g. LoadHand("barrett").
HandModel LoadHand(std::string_view name);

}  // namespace capgrasp
