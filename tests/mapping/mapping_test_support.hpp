#pragma once
// What several mapping test files share: the degree and the real KITTI scans.

#include <numbers>
#include <vector>

#include "mapping/kitti_scan.hpp"
#include "tests/test_support.hpp"

namespace zenea::test {

inline constexpr double kDeg = std::numbers::pi / 180.0;  // one degree in radians
inline double degrees(double radians) { return radians * 180.0 / std::numbers::pi; }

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
