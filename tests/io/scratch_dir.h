// One scratch directory per io test process, removed when the process ends: temp(name) is a
// path in it.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <unistd.h>

namespace labelmesh {

class ScratchDir : public ::testing::Environment {
public:
  static std::filesystem::path path() {
    static const std::filesystem::path dir = [] {
      std::filesystem::path p =
          std::filesystem::temp_directory_path() / ("labelmesh_io_" + std::to_string(::getpid()));
      std::filesystem::create_directories(p);
      return p;
    }();
    return dir;
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(path(), ec);
  }
};

inline const auto* const scratch_dir_environment =
    ::testing::AddGlobalTestEnvironment(new ScratchDir);

inline std::string temp(const std::string& name) {
  return (ScratchDir::path() / name).string();
}

} // namespace labelmesh
