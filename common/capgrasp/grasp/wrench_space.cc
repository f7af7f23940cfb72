#include "capgrasp/grasp/wrench_space.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <numbers>
#include <sstream>
#include <string>

#include "capgrasp/grasp/expanding_polytope.h"
#include "capgrasp/util/error.h"

extern "C" {
#include <libqhull_r/qhull_ra.h>
}

namespace capgrasp {
namespace {

// qhull options. We keep the exact input points and let qhull merge coplanar facets (its
// default for 6-D, 'Qx' and 'C-0'), so every facet hyperplane is spanned by input wrenches and
// the known-answer sets (+-e_i, the simplex) come out exact to rounding; 'Qt' triangulates the
// merged facets so the output is simplicial for the volume ('FA'). 'QJ' (joggle) is only a
// fallback for inputs where merging reports a precision error: it perturbs the points by about
// 1e-11 of their range, which would make epsilon differ between otherwise equal inputs.
constexpr const char* kPrimaryFlags = "qhull Qt";
constexpr const char* kFallbackFlags = "qhull QJ";

// A FILE* that collects qhull's messages in memory instead of printing them.
class MessageStream {
 public:
  MessageStream() : file_(open_memstream(&buffer_, &size_)) {
    if (!file_) throw Error(ErrorKind::kDevice, "qhull: could not open a message stream");
  }
  ~MessageStream() {
    std::fclose(file_);
    std::free(buffer_);
  }
  MessageStream(const MessageStream&) = delete;
  MessageStream& operator=(const MessageStream&) = delete;

  FILE* get() const { return file_; }
  std::string Text() {
    std::fflush(file_);
    std::string text = buffer_ ? std::string(buffer_, size_) : std::string();
    // The first line is enough in an exception (qhull adds pages of help after it).
    if (auto end = text.find('\n'); end != std::string::npos) text.resize(end);
    return text;
  }

 private:
  char* buffer_ = nullptr;
  std::size_t size_ = 0;
  FILE* file_ = nullptr;
};

// One run of reentrant qhull: owns the qhT and frees all of its memory, also after an error.
class QhullRun {
 public:
  explicit QhullRun(FILE* messages) : qh_(std::make_unique<qhT>()), messages_(messages) {
    qh_zero(qh_.get(), messages_);
  }
  ~QhullRun() {
    int curlong = 0;
    int totlong = 0;
    qh_freeqhull(qh_.get(), !qh_ALL);
    qh_memfreeshort(qh_.get(), &curlong, &totlong);
  }
  QhullRun(const QhullRun&) = delete;
  QhullRun& operator=(const QhullRun&) = delete;

  // Runs qhull on `points` (dim-major, kept alive by the caller for the life of this object).
  // qh_new_qhull sets its own setjmp: every qhull error comes back here as a non-zero code.
  int Run(std::vector<coordT>& points, int dim, const char* flags) {
    std::string command = flags;
    return qh_new_qhull(qh_.get(),
                        dim,
                        static_cast<int>(points.size()) / dim,
                        points.data(),
                        False,
                        command.data(),
                        nullptr,
                        messages_);
  }
  qhT* get() const { return qh_.get(); }

 private:
  std::unique_ptr<qhT> qh_;
  FILE* messages_;
};

struct HullResult {
  int exit_code = 0;
  std::string message;
  bool inside = false;
  double min_distance = 0.0;
  double volume = 0.0;
  int num_facets = 0;
};

HullResult ComputeHull(std::vector<coordT>& points,
                       const char* flags,
                       const WrenchSpaceOptions& options) {
  MessageStream messages;
  HullResult result;
  std::string command = flags;
  if (options.compute_volume) command += " FA";
  QhullRun run(messages.get());
  result.exit_code = run.Run(points, 6, command.c_str());
  if (result.exit_code != 0) {
    result.message = messages.Text();
    return result;
  }
  qhT* qh = run.get();  // FORALLfacets refers to `qh`
  facetT* facet = nullptr;
  result.inside = true;
  result.min_distance = std::numeric_limits<double>::infinity();
  FORALLfacets {
    CAPGRASP_CHECK(facet->normal != nullptr, "qhull facet without a hyperplane");
    // Outward unit normal n and offset b with n.x + b = 0 on the facet and < 0 inside, so the
    // origin's distance inside the facet is -b.
    const double distance = -facet->offset;
    if (distance < options.closure_tolerance) result.inside = false;
    result.min_distance = std::min(result.min_distance, distance);
    ++result.num_facets;
  }
  if (options.compute_volume) result.volume = qh->totvol;
  return result;
}

int AffineRank(std::span<const Wrench> wrenches, double tolerance) {
  if (wrenches.size() < 2) return 0;
  Wrench mean = Wrench::Zero();
  for (const auto& w : wrenches) mean += w;
  mean /= static_cast<double>(wrenches.size());
  Eigen::MatrixXd centred(static_cast<Eigen::Index>(wrenches.size()), 6);
  for (std::size_t i = 0; i < wrenches.size(); ++i)
    centred.row(static_cast<Eigen::Index>(i)) = (wrenches[i] - mean).transpose();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(centred);
  const auto& s = svd.singularValues();
  if (s.size() == 0 || s(0) <= 0.0) return 0;
  int rank = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (s(i) > tolerance * s(0)) ++rank;
  return rank;
}

bool IsPrecisionError(int code) {
  return code == qh_ERRprec || code == qh_ERRtopology || code == qh_ERRwide;
}

std::string VectorText(const Eigen::Vector3d& v) {
  std::ostringstream out;
  out.precision(17);
  out << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return out.str();
}

}  // namespace

std::string_view ClosureStateName(ClosureState state) {
  switch (state) {
    case ClosureState::kNoContacts:
      return "no_contacts";
    case ClosureState::kDegenerate:
      return "degenerate";
    case ClosureState::kNotClosed:
      return "not_closed";
    case ClosureState::kClosed:
      return "closed";
  }
  return "unknown";
}

void WrenchSpaceOptions::Validate() const {
  if (!std::isfinite(mu) || mu < 0.0)
    ThrowInvalid("WrenchSpaceOptions.mu must be finite and >= 0, got " + std::to_string(mu));
  if (friction_edges < 3)
    ThrowInvalid("WrenchSpaceOptions.friction_edges must be >= 3, got " +
                 std::to_string(friction_edges));
  if (!(rank_tolerance > 0.0 && rank_tolerance < 1.0))
    ThrowInvalid("WrenchSpaceOptions.rank_tolerance must be in (0, 1), got " +
                 std::to_string(rank_tolerance));
  if (!std::isfinite(closure_tolerance) || closure_tolerance < 0.0)
    ThrowInvalid("WrenchSpaceOptions.closure_tolerance must be finite and >= 0, got " +
                 std::to_string(closure_tolerance));
}

std::vector<Wrench> ContactWrenches(std::span<const GraspContact> contacts,
                                    const Eigen::Vector3d& center_of_mass,
                                    double torque_radius,
                                    const WrenchSpaceOptions& options) {
  options.Validate();
  if (!center_of_mass.allFinite())
    ThrowInvalid("center_of_mass must be finite, got " + VectorText(center_of_mass));
  if (!std::isfinite(torque_radius) || torque_radius <= 0.0)
    ThrowInvalid("torque_radius must be finite and > 0, got " + std::to_string(torque_radius));
  const int k = options.friction_edges;
  std::vector<Wrench> wrenches;
  wrenches.reserve(contacts.size() * static_cast<std::size_t>(k));
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    const auto& contact = contacts[i];
    const std::string name = "contacts[" + std::to_string(i) + "]";
    if (!contact.point.allFinite())
      ThrowInvalid(name + ".point must be finite, got " + VectorText(contact.point));
    if (!contact.normal.allFinite())
      ThrowInvalid(name + ".normal must be finite, got " + VectorText(contact.normal));
    const double length = contact.normal.norm();
    if (!(length > 1e-12))
      ThrowInvalid(name + ".normal must be non-zero, got " + VectorText(contact.normal));
    const Eigen::Vector3d n = contact.normal / length;
    // The tangent convention of grasp-quality.md: tx = n x (1,0,0), or n x (0,0,1) when n is
    // parallel to x; ty = n x tx (both made unit: they span the cone's base circle).
    Eigen::Vector3d tx = n.cross(Eigen::Vector3d::UnitX());
    if (tx.norm() < 1e-6) tx = n.cross(Eigen::Vector3d::UnitZ());
    tx.normalize();
    const Eigen::Vector3d ty = n.cross(tx);
    const Eigen::Vector3d arm = contact.point - center_of_mass;
    for (int j = 0; j < k; ++j) {
      const double angle = 2.0 * std::numbers::pi * j / k;
      const Eigen::Vector3d f = n + options.mu * (std::cos(angle) * tx + std::sin(angle) * ty);
      Wrench w;
      w.head<3>() = f;
      w.tail<3>() = arm.cross(f) / torque_radius;
      wrenches.push_back(w);
    }
  }
  return wrenches;
}

GraspQuality EvaluateWrenchSet(std::span<const Wrench> wrenches,
                               const WrenchSpaceOptions& options) {
  options.Validate();
  GraspQuality quality;
  quality.num_wrenches = static_cast<int>(wrenches.size());
  if (wrenches.empty()) return quality;  // kNoContacts
  for (std::size_t i = 0; i < wrenches.size(); ++i)
    if (!wrenches[i].allFinite())
      ThrowInvalid("wrenches[" + std::to_string(i) + "] must be finite");

  // Rank first: qhull needs a full-dimensional set, and a flat one (two antipodal contacts,
  // all contacts on a line) is an answer ("degenerate"), not an error.
  quality.rank = AffineRank(wrenches, options.rank_tolerance);
  if (quality.rank < 6) {
    quality.state = ClosureState::kDegenerate;
    return quality;
  }

  if (!options.compute_volume) {
    const ExpandingPolytopeResult e = ExpandingPolytopeEpsilon(wrenches, options.closure_tolerance);
    using Status = ExpandingPolytopeResult::Status;
    if (e.status == Status::kClosed || e.status == Status::kNotClosed) {
      quality.state =
          e.status == Status::kClosed ? ClosureState::kClosed : ClosureState::kNotClosed;
      quality.epsilon = e.epsilon;
      quality.num_facets = e.facets;
      return quality;
    }
    // kDegenerate by its stricter test, or numerically unsure: qhull decides.
  }

  std::vector<coordT> points;
  points.reserve(wrenches.size() * 6);
  for (const auto& w : wrenches)
    for (int c = 0; c < 6; ++c) points.push_back(w(c));

  HullResult hull = ComputeHull(points, kPrimaryFlags, options);
  if (IsPrecisionError(hull.exit_code)) {
    std::vector<coordT> copy = points;  // QJ may keep pointers into its input: a fresh array
    hull = ComputeHull(copy, kFallbackFlags, options);
  }
  if (hull.exit_code == qh_ERRsingular) {
    // Full rank by our tolerance but flat to qhull's: numerically degenerate.
    quality.state = ClosureState::kDegenerate;
    return quality;
  }
  if (hull.exit_code != 0)
    throw Error(ErrorKind::kDevice,
                "qhull failed (code " + std::to_string(hull.exit_code) + ") on " +
                    std::to_string(wrenches.size()) + " wrenches: " + hull.message);

  quality.num_facets = hull.num_facets;
  quality.volume = hull.volume;
  if (hull.inside && hull.num_facets > 0) {
    quality.state = ClosureState::kClosed;
    quality.epsilon = hull.min_distance;
  } else {
    quality.state = ClosureState::kNotClosed;
    quality.epsilon = 0.0;
  }
  return quality;
}

GraspQuality EvaluateGrasp(std::span<const GraspContact> contacts,
                           const Eigen::Vector3d& center_of_mass,
                           double torque_radius,
                           const WrenchSpaceOptions& options) {
  const std::vector<Wrench> wrenches =
      ContactWrenches(contacts, center_of_mass, torque_radius, options);
  return EvaluateWrenchSet(wrenches, options);
}

}  // namespace capgrasp
