#include "capwatch/testing/temp_dir.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <iterator>

namespace capwatch::testing {

std::string data_path(const std::string& relative) {
  return std::string(CAPWATCH_SOURCE_DIR) + "/data/" + relative;
}

std::string third_party_irb120_dir() {
  return std::string(CAPWATCH_SHARED_DATA_DIR) + "/abb_irb120_3_58";
}

TempDir::TempDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "_" + info->name();
  for (char& c : name) {
    if (c == '/') c = '_';  // parameterised tests
  }
  path_ = std::filesystem::temp_directory_path() /
          ("capwatch_" + std::to_string(::getpid()) + "_" + name);
  std::filesystem::remove_all(path_);
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string TempDir::file(const std::string& name, const std::string& content) const {
  const std::filesystem::path p = path_ / name;
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << content;
  return p.string();
}

std::string TempDir::path(const std::string& name) const { return (path_ / name).string(); }

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace capwatch::testing
