// The "crosstests" computation of the complete release (the seed paper's cross-testing, done
// offline): each stored grasp g of model i, at instance (scale) s_i, is carried into the frame of
// each of i's nearest neighbours j by the stored neighbour alignment (j -> i at scale 1.0), onto
// the instance of j whose bounding radius is nearest i's instance radius, and tested there by
// approach-to-contact and the static analysis (transfer.h); the direct test (no approach) is
// recorded beside it. With the dynamic analysis (CrossTestOptions::analysis) the test after
// approach-to-contact is the dynamic one (dynamics/grasp_analysis.h) and `state` says whether it
// closed; the direct test stays static; a target whose mass cannot be computed (a mesh without
// volume) is not tested. Carrying between scales maps the palm origin p to
// s_j T^-1 (p / s_i) and turns the palm by T's rotation inverted: the hand keeps its size and
// its place relative to the object.
// Pure functions; CrossTestModel is safe to run for many models on many threads at once.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

#include "capgrasp/dynamics/grasp_analysis.h"
#include "capgrasp/grasp/autograsp.h"
#include "capgrasp/grasp/transfer.h"
#include "capgrasp/hand/hand_model.h"
#include "capgrasp/store/grasps_store.h"
#include "capgrasp/store/neighbours_store.h"
#include "capgrasp/store/release_store.h"

namespace capgrasp::release {

struct CrossTestOptions {
  int neighbours = 10;         // nearest neighbours each grasp is tested on, >= 1
  TransferOptions transfer;    // approach-to-contact (3 cm back-off)
  AutoGraspOptions autograsp;  // closing and quality (autograsp.quality.mu: the release's mu)
  GraspAnalysis analysis = GraspAnalysis::kStatic;  // of the test after approach-to-contact
  DynamicGraspOptions dynamic;  // kDynamic (its quality.mu is set from autograsp's)
  void Validate() const;        // throws Error(kInvalidInput) naming the field
};

// One neighbour j of the model: its rank, alignment, mesh (scale 1.0) and instances.
struct CrossTestTarget {
  int neighbour_rank = 0;
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();  // j -> i at scale 1.0
  std::shared_ptr<const Mesh> mesh;
  std::vector<store::InstanceRecord> instances;
};

struct CrossTestInput {
  std::int64_t model_id = 0;
  std::vector<store::InstanceRecord> instances;  // of model i
  std::vector<store::StoredGrasp> grasps;        // of model i, every instance
  std::vector<CrossTestTarget> targets;          // by neighbour rank, at most options.neighbours
};

// Index of the instance whose sphere radius is nearest `radius_m` (ties: the first, i.e. the
// lower instance id). Throws Error(kInvalidInput) for no instances.
std::size_t NearestInstance(const std::vector<store::InstanceRecord>& instances, double radius_m);

// The palm pose of a grasp of i at scale s_i carried into j's instance frame at scale s_j.
Eigen::Isometry3d CarryPose(const Eigen::Isometry3d& palm_in_i,
                            double scale_i,
                            const Eigen::Isometry3d& j_to_i,
                            double scale_j);

// Every cross-test of the model's grasps, sorted by (instance, rank, target instance).
std::vector<store::CrossTestRecord> CrossTestModel(const HandModel& hand,
                                                   const CrossTestInput& input,
                                                   const CrossTestOptions& options);

}  // namespace capgrasp::release
