#pragma once
// Shared by the kinematics tests: paths of the shipped models and a scratch folder per test.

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
inline const std::string kThirdParty = std::string(CAPWATCH_SHARED_DATA_DIR) + "/abb_irb120_3_58";

/// A fresh folder under the system temp dir, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            ("capwatch_kin_" + std::string(info->test_suite_name()) + "_" + info->name());
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  std::string file(const std::string& name, const std::string& content) const {
    const std::filesystem::path p = path_ / name;
    std::filesystem::create_directories(p.parent_path());
    std::ofstream(p) << content;
    return p.string();
  }
  std::string path() const { return path_.string(); }

 private:
  std::filesystem::path path_;
};

}  // namespace capwatch::kinematics::testing
