// A scratch folder for a test: named after the program and its process, so that test
// programs run in parallel do not meet, and removed with everything in it at the end of the
// scope.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

struct ScratchDir {
  explicit ScratchDir(const std::string& stem)
      : dir(std::filesystem::temp_directory_path() / (stem + "-" + std::to_string(getpid()))) {
    std::filesystem::create_directories(dir);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  std::filesystem::path dir;
};
