#pragma once
// Shared by the kinematics tests: paths of the shipped models (scratch folders: tests/support).

#include "capwatch/testing/temp_dir.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace capwatch::kinematics::testing {

inline std::string data_path(const std::string& relative) {
  return std::string(CAPWATCH_SOURCE_DIR) + "/data/" + relative;
}
inline const std::string kUrdf = data_path("robots/irb120.urdf");
inline const std::string kDh = data_path("robots/irb120_dh.ini");
inline const std::string kCapsules = data_path("robots/irb120.capsules.ini");
inline const std::string kCell = data_path("cells/two_irb120.ini");
inline const std::string kThirdParty = capwatch::testing::third_party_irb120_dir();
using capwatch::testing::TempDir;

/// A capsule file for the 6-joint IRB 120 with a tool capsule and a static base capsule (written
/// into a TempDir by the tests that need one).
inline constexpr const char* kToolAndBaseCapsules = R"([links]
link1_radius_m = 0.1
link2_radius_m = 0.1
link3_radius_m = 0.1
link4_radius_m = 0.1
link5_radius_m = 0.1
link6_radius_m = 0.1
[tool]
length_m = 0.15   # along the approach axis
radius_m = 0.03
[base]
p0_m = 0,0,0
p1_m = 0,0,0.29
radius_m = 0.22
)";


}  // namespace capwatch::kinematics::testing
