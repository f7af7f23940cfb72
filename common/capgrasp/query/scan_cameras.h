// Where simulated sensors stand for a scan query of a given solid angle: the camera at the
// centre direction and a ring on the cap's boundary (3 cameras for pi/3, 4 for pi and 2pi; 4pi:
// a ring of 4 at 90 degrees and the antipode), so the scan's estimated Omega is the nominal one
// (the retrieval and alignment benchmarks' layout); or the database cap's own layout turned
// onto the centre direction. SimulateSensorScan renders such a layout with the simulated
// sensor (the scan benchmark's scans and the release's "priors" stage). Pure functions;
// SimulateSensorScan only reads the scene (thread-safe).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <span>
#include <vector>

#include "capgrasp/geometry/stats.h"
#include "capgrasp/query/scan_cap.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/sensor.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp {

// Unit directions (object -> camera), the centre first. `center` must be non-zero.
std::vector<Eigen::Vector3d> RingCameraDirections(const Eigen::Vector3d& center, SolidAngle omega);

// The database cap's own layout around `center`: the members of the cap of `omega` around the
// lattice view nearest `center`, turned so that view falls on `center` (1, 4, 12, 30 or 60
// directions), the centre first.
std::vector<Eigen::Vector3d> CapLayoutDirections(const Eigen::Vector3d& center, SolidAngle omega);

// SplitMix64 finaliser: well-mixed seeds from structured integers.
std::uint64_t MixSeed(std::uint64_t x);

// A simulated sensor's distance to the object's sphere centre, metres: 0.5-1.0 m drawn from
// `seed`'s top 53 bits (the grasping range of a depth camera), at least radius + 0.2 m.
double SensorDistanceM(std::uint64_t seed, double radius_m);

// The bounding radius a simulated sensor sees an object at: its own within [0.02, 0.45] m, 0.15 m
// otherwise (unitless collections brought to a graspable size before they are scanned).
double SensorScanRadiusM(double radius_m);

// A scan's centre direction k of a model: its oriented-bounding-box face directions in the
// order +axis 0, -axis 0, +axis 1, -axis 1, +axis 2, -axis 2 (k in 0..5).
Eigen::Vector3d BoxFaceDirection(const MeshStats& stats, int k);

// One simulated depth frame per direction (object -> camera, non-zero): the sensor (640 x 480,
// fx = fy = 525 px) at SensorDistanceM from `target` (the bounding sphere's centre, radius
// `radius_m`), looking at it, rendered with `noise` (its seed replaced per frame: frame f's seed,
// distance and noise come from MixSeed(seed ^ f)).
std::vector<DepthFrame> SimulateSensorScan(const EmbreeScene& scene,
                                           const Eigen::Vector3d& target,
                                           double radius_m,
                                           std::span<const Eigen::Vector3d> directions,
                                           std::uint64_t seed,
                                           const SensorNoise& noise);

}  // namespace capgrasp
