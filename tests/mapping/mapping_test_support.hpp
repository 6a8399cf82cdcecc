#pragma once
// What several mapping test files share: the degree, the paper's example plane, the angle
// between two directions and the real KITTI scans.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "mapping/kitti_scan.hpp"
#include "tests/test_support.hpp"

namespace zenea::test {

inline constexpr double kDeg = std::numbers::pi / 180.0;  // one degree in radians
inline double degrees(double radians) { return radians * 180.0 / std::numbers::pi; }

// The paper's example revolution: theta = 130.7 deg, phi = 18.82 deg, h = 174.5 cm.
inline constexpr double kPaperTheta = 130.7 * kDeg;
inline constexpr double kPaperPhi = 18.82 * kDeg;
inline constexpr double kPaperHeight = 1.745;

/// The angle between two directions (any lengths), in radians.
inline double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

/// The real KITTI HDL-64E scans in shared_data("kitti_hdl64e_scans"), in file order, each
/// revolution's index its position.
inline std::vector<sensor::Revolution> kitti_scans() {
  std::vector<sensor::Revolution> scans;
  for (const auto& path : mapping::list_kitti_scans(shared_data("kitti_hdl64e_scans"))) {
    scans.push_back(mapping::read_kitti_scan(path));
    scans.back().index = scans.size() - 1;
  }
  return scans;
}

}  // namespace zenea::test
