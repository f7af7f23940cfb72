// Where simulated sensors stand for a scan query of a given solid angle: the camera at the
// centre direction and a ring on the cap's boundary (3 cameras for pi/3, 4 for pi and 2pi; 4pi:
// a ring of 4 at 90 degrees and the antipode), so the scan's estimated Omega is the nominal one
// (the retrieval and alignment benchmarks' layout); or the database cap's own layout turned
// onto the centre direction. Pure functions.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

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

}  // namespace capgrasp
