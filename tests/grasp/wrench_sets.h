// Wrench sets with known hulls, shared by the quality and expanding-polytope tests
// (shared/reference/grasp-quality.md): the +-e_i cross-polytope (epsilon 1/sqrt 6) and the
// regular 6-simplex of circumradius 1 (epsilon = inradius = 1/6).
#pragma once

#include <Eigen/SVD>
#include <vector>

#include "capgrasp/grasp/wrench_space.h"

namespace capgrasp::testing {

inline std::vector<Wrench> CrossPolytope() {
  std::vector<Wrench> w;
  for (int i = 0; i < 6; ++i) {
    w.push_back(Wrench::Unit(i));
    w.push_back(-Wrench::Unit(i));
  }
  return w;
}

// The standard basis of R^7 centred and scaled, in an orthonormal basis of the sum-zero plane.
inline std::vector<Wrench> RegularSimplex() {
  Eigen::Matrix<double, 7, 7> centred =
      Eigen::Matrix<double, 7, 7>::Identity() - Eigen::Matrix<double, 7, 7>::Constant(1.0 / 7);
  Eigen::JacobiSVD<Eigen::Matrix<double, 7, 7>> svd(centred, Eigen::ComputeFullU);
  const Eigen::Matrix<double, 7, 6> basis = svd.matrixU().leftCols<6>();
  std::vector<Wrench> w;
  for (int i = 0; i < 7; ++i) {
    const Wrench v = basis.transpose() * centred.col(i);
    w.push_back(v / v.norm());
  }
  return w;
}

}  // namespace capgrasp::testing
