// Grasp wrench space and the Ferrari-Canny L1 quality (epsilon), exactly as
// shared/reference/grasp-quality.md defines them: each contact's friction cone is linearised by
// k edges f_ij = n_i + mu (cos(2 pi j/k) tx + sin(2 pi j/k) ty), each edge gives the wrench
// w_ij = [f_ij; (p_i - c) x f_ij / rho], and the grasp wrench space is the convex hull of all
// w_ij (6-D, reentrant qhull). epsilon is the distance from the origin to the nearest hull
// facet when the origin is strictly inside the hull (force closure), else 0.
//
// Units: SI (metres) for points and rho; wrenches are unitless (forces per unit normal force,
// torques divided by rho), so epsilon is invariant to rigid motions and uniform scaling.
// Failure tiers: bad inputs (non-finite values, zero normals, mu < 0, rho <= 0, k < 3) throw
// Error(kInvalidInput) naming the field; a qhull failure that is not a degenerate input throws
// Error(kDevice) with qhull's message. Thread-safe: every call owns its own qhull state (qhT).
//
// Two exact routes to epsilon: the whole hull (qhull; needed for the volume) or, when no volume
// is asked for, an expanding polytope that builds only the facets near the origin
// (expanding_polytope.h; ~145x faster on the mug's grasps, equal to qhull's epsilon to 4e-9, and
// qhull's fallback where it is numerically unsure).
#pragma once

#include <Eigen/Core>
#include <span>
#include <string_view>
#include <vector>

namespace capgrasp {

using Wrench = Eigen::Matrix<double, 6, 1>;  // [force; torque / rho]

// One point contact on the object.
struct GraspContact {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();    // on the object surface, metres
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // inward (into the object); normalised here
};

// Why a grasp has the epsilon it has. Stored values: never renumber.
enum class ClosureState {
  kNoContacts = 0,  // no contacts (or no wrenches) at all
  kDegenerate = 1,  // the wrenches span fewer than 6 dimensions (e.g. two antipodal contacts)
  kNotClosed = 2,   // full-dimensional hull, but the origin is not strictly inside it
  kClosed = 3,      // force closure: the origin is strictly inside; epsilon > 0
};
// "no_contacts", "degenerate", "not_closed", "closed".
std::string_view ClosureStateName(ClosureState state);

struct WrenchSpaceOptions {
  // Coulomb friction coefficient between the hand and the object; >= 0.
  double mu = 0.5;
  // k, the number of edges linearising each friction cone; >= 3.
  int friction_edges = 8;
  // A singular value of the centred wrench matrix below rank_tolerance times the largest one
  // counts as a missing dimension (state kDegenerate). In (0, 1).
  double rank_tolerance = 1e-9;
  // The origin counts as strictly inside only when it is at least this far (in wrench units)
  // inside every facet; >= 0.
  double closure_tolerance = 1e-10;
  // Also compute the 6-D hull volume. This needs the whole hull (qhull, option FA), which then
  // gives epsilon too; false: epsilon from the expanding polytope, volume left 0.
  bool compute_volume = true;

  // Throws Error(kInvalidInput) naming the first bad field and its value.
  void Validate() const;
};

struct GraspQuality {
  ClosureState state = ClosureState::kNoContacts;
  double epsilon = 0.0;  // Ferrari-Canny L1 epsilon; > 0 only when state == kClosed
  double volume = 0.0;   // 6-D volume of the hull; 0 for kNoContacts and kDegenerate
  int rank = 0;          // affine rank of the wrench set, 0..6
  int num_wrenches = 0;
  int num_facets = 0;  // facets of the hull built (qhull's, or the expanding polytope's)
};

// The k wrenches of every contact, contact by contact, edge by edge (k * contacts.size()).
// torque_radius is rho (> 0), e.g. the largest distance from the centre of mass to the mesh.
std::vector<Wrench> ContactWrenches(std::span<const GraspContact> contacts,
                                    const Eigen::Vector3d& center_of_mass,
                                    double torque_radius,
                                    const WrenchSpaceOptions& options = {});

// Quality of a raw 6-D wrench set (the hull of the given points); mu and friction_edges are
// unused here. The known-answer tests use it on the +-e_i set and the regular 6-simplex.
GraspQuality EvaluateWrenchSet(std::span<const Wrench> wrenches,
                               const WrenchSpaceOptions& options = {});

// ContactWrenches followed by EvaluateWrenchSet.
GraspQuality EvaluateGrasp(std::span<const GraspContact> contacts,
                           const Eigen::Vector3d& center_of_mass,
                           double torque_radius,
                           const WrenchSpaceOptions& options = {});

}  // namespace capgrasp
