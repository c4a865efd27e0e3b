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


}  // namespace capwatch::kinematics::testing
