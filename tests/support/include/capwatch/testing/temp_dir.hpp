#pragma once
// Shared test scaffolding: a scratch folder per test and the paths of the shipped data.

#include <filesystem>
#include <string>

namespace capwatch::testing {

/// A file or folder of the repository's data/ ("cells/two_irb120.ini").
std::string data_path(const std::string& relative);
/// The third-party IRB 120 description beside the repository (tests that read it skip visibly
/// when it is absent).
std::string third_party_irb120_dir();

/// The bytes of a file (empty when it cannot be read): what a test compares a file against.
std::string slurp(const std::string& path);

/// A fresh folder under the system temp dir, named after the running test, removed at its end.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  /// Writes `content` to `name` (parent folders created) and returns its path.
  std::string file(const std::string& name, const std::string& content) const;
  /// The path of `name` inside the folder (not created).
  std::string path(const std::string& name) const;
  /// The folder itself.
  std::string path() const { return path_.string(); }

 private:
  std::filesystem::path path_;
};

}  // namespace capwatch::testing
