// Test support: a fresh folder under the system temp dir, removed with everything in it at
// scope end.
#pragma once
#include <chrono>
#include <filesystem>
#include <random>
#include <string>

namespace handtrack::testing {

class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "handtrack_test") {
    std::random_device rd;
    const auto stamp = std::chrono::steady_clock::now().time_since_epoch().count();
    path_ = std::filesystem::temp_directory_path() /
            (prefix + "_" + std::to_string(stamp) + "_" + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  // The folder itself, or a name inside it.
  std::string path(const std::string& name = "") const {
    return name.empty() ? path_.string() : (path_ / name).string();
  }
  std::string file(const std::string& name) const { return path(name); }

 private:
  std::filesystem::path path_;
};

}  // namespace handtrack::testing
