#include "capgrasp/plan/scan_seat.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "capgrasp/grasp/collision.h"
#include "capgrasp/plan/point_grid.h"
#include "capgrasp/util/error.h"

namespace capgrasp::plan {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Interval {
  double in = kInf, out = -kInf;
  bool empty() const { return !(in <= out); }
  void Join(const Interval& o) {
    in = std::min(in, o.in);
    out = std::max(out, o.out);
  }
};

// t with |q + t d|^2 <= r^2 (|d| = 1): a ball about the origin.
Interval Ball(const Eigen::Vector3d& q, const Eigen::Vector3d& d, double r) {
  const double b = q.dot(d), c = q.squaredNorm() - r * r, disc = b * b - c;
  if (disc < 0) return {};
  const double s = std::sqrt(disc);
  return {-b - s, -b + s};
}

Interval Slab(double q, double d, double h) {
  if (std::abs(d) < 1e-12) return std::abs(q) <= h ? Interval{-kInf, kInf} : Interval{};
  const double a = (-h - q) / d, b = (h - q) / d;
  return {std::min(a, b), std::max(a, b)};
}

// A radius about the primitive's origin that holds all of it.
double BoundingRadius(const Primitive& prim) {
  switch (prim.kind) {
    case Primitive::Kind::kBox:
      return prim.half_size.norm();
    case Primitive::Kind::kSphere:
      return prim.radius;
    case Primitive::Kind::kCapsule:
      return prim.half_length + prim.radius;
  }
  return kInf;
}

Interval Intersect(Interval a, const Interval& b) {
  a.in = std::max(a.in, b.in);
  a.out = std::min(a.out, b.out);
  return a;
}

// The travel t at which the point q - t d (primitive frame) is inside the primitive.
Interval Inside(const Primitive& prim, const Eigen::Vector3d& q, const Eigen::Vector3d& d) {
  switch (prim.kind) {
    case Primitive::Kind::kBox: {
      Interval i{-kInf, kInf};
      for (int k = 0; k < 3 && !i.empty(); ++k)
        i = Intersect(i, Slab(q[k], d[k], prim.half_size[k]));
      return i;
    }
    case Primitive::Kind::kSphere:
      return Ball(q, d, prim.radius);
    case Primitive::Kind::kCapsule: {
      // Convex: the union of the cylinder's and the two end balls' intervals is one interval.
      Interval i;
      const Eigen::Vector2d qxy(q.x(), q.y()), dxy(d.x(), d.y());
      const double dd = dxy.squaredNorm();
      if (dd > 1e-24) {
        const double b = qxy.dot(dxy) / dd,
                     c = (qxy.squaredNorm() - prim.radius * prim.radius) / dd;
        const double disc = b * b - c;
        if (disc >= 0) {
          const Interval cyl{-b - std::sqrt(disc), -b + std::sqrt(disc)};
          i.Join(Intersect(cyl, Slab(q.z(), d.z(), prim.half_length)));
        }
      } else if (qxy.norm() <= prim.radius) {
        i.Join(Slab(q.z(), d.z(), prim.half_length));
      }
      const Eigen::Vector3d end(0, 0, prim.half_length);
      for (const Interval& e : {Ball(q - end, d, prim.radius), Ball(q + end, d, prim.radius)})
        if (!e.empty()) i.Join(e);
      return i;
    }
  }
  return {};
}

}  // namespace

void SeatOptions::Validate() const {
  auto finite_nonneg = [](double v, const char* field) {
    if (!std::isfinite(v) || v < 0)
      ThrowInvalid(std::string("seat options: ") + field + " must be finite and >= 0");
  };
  finite_nonneg(search_back_m, "search_back_m");
  finite_nonneg(search_ahead_m, "search_ahead_m");
  finite_nonneg(gap_m, "gap_m");
  if (touch_points < 1) ThrowInvalid("seat options: touch_points must be >= 1");
  if (!(max_from_behind_cos >= -1 && max_from_behind_cos <= 1))
    ThrowInvalid("seat options: max_from_behind_cos must be in [-1, 1]");
}

SeatResult SeatOnScan(const HandModel& hand,
                      const Eigen::Isometry3d& palm_world,
                      const Eigen::Vector3d& approach_world,
                      const Eigen::VectorXd& joint_values,
                      std::span<const Eigen::Vector3d> points,
                      const Eigen::Vector3d& toward_cameras,
                      const SeatOptions& options) {
  SeatResult result;
  // The hand moving along `approach` toward the cameras comes from the unseen side.
  if (approach_world.dot(toward_cameras) > options.max_from_behind_cos) return result;
  const double t_start = -options.search_back_m, t_end = options.search_ahead_m;
  const std::vector<Eigen::Isometry3d> links = hand.LinkPosesFromJoints(joint_values);
  std::vector<Primitive> prims;
  for (std::size_t l = 0; l < hand.links().size(); ++l)
    for (const CollisionShape& shape : hand.links()[l].collision)
      if (shape.kind != CollisionShape::Kind::kMesh)
        prims.push_back(Primitive::FromShape(shape, palm_world * links[l] * shape.pose));
  // The points in a frame whose third axis is the approach: a link swept along it stays inside
  // a box as wide as the link's bounding sphere there, so a grid of the points in that frame
  // hands each link only the points near its sweep.
  const Eigen::Vector3d w = approach_world, u = w.unitOrthogonal(), v = w.cross(u);
  std::vector<Eigen::Vector3d> local(points.size());
  for (std::size_t i = 0; i < points.size(); ++i)
    local[i] = {points[i].dot(u), points[i].dot(v), points[i].dot(w)};
  const PointGrid grid(local, 32);
  // Each point's first entry into the swept hand; a point inside at the start is noise or a
  // surface the pre-grasp already holds, counted, not a contact. Whether a point is inside at
  // the start and its earliest entry do not depend on the order the links are taken in.
  std::vector<double> entry(points.size(), kInf);
  std::vector<char> inside_at_start(points.size(), 0);
  for (const Primitive& prim : prims) {
    const double r = BoundingRadius(prim) * (1 + 1e-9) + 1e-9;
    const Eigen::Vector3d c = prim.pose.translation();
    const Eigen::Vector3d cl(c.dot(u), c.dot(v), c.dot(w));
    const Eigen::AlignedBox3d sweep(cl - Eigen::Vector3d(r, r, r - t_start),
                                    cl + Eigen::Vector3d(r, r, r + t_end));
    const Eigen::Matrix3d r_t = prim.pose.linear().transpose();
    const Eigen::Vector3d d = r_t * (-approach_world);
    grid.ForEachNear(sweep, [&](int j) {
      if (inside_at_start[j]) return;
      const Interval i = Inside(prim, r_t * (points[j] - c), d);
      if (i.empty() || i.out < t_start || i.in > t_end) return;
      if (i.in <= t_start)
        inside_at_start[j] = 1;
      else
        entry[j] = std::min(entry[j], i.in);
    });
  }
  std::vector<double> entries;
  for (std::size_t j = 0; j < points.size(); ++j) {
    if (inside_at_start[j])
      ++result.points_inside_at_start;
    else if (entry[j] < kInf)
      entries.push_back(entry[j]);
  }
  const std::size_t k = static_cast<std::size_t>(options.touch_points);
  if (entries.size() < k) return result;
  std::nth_element(entries.begin(), entries.begin() + (k - 1), entries.end());
  result.seated = true;
  result.travel_m = std::max(t_start, entries[k - 1] - options.gap_m);
  return result;
}

}  // namespace capgrasp::plan
