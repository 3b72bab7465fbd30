// Shared by the fit tests: the dlib model loaded once per test binary, the photos.
#pragma once

#include <gtest/gtest.h>

#include "render/data_paths.h"
#include "render/fit.h"
#include "render/image_io.h"

namespace feri::test {

inline const render::LandmarkDetector& detector() {
  static const render::LandmarkDetector d;  // 100 MB: once
  return d;
}

}  // namespace feri::test

// Skips the test when the setup cache lacks the photo.
#define REQUIRE_DATA(var, item)                                                                \
  auto var##_found = feri::data::find(item);                                                   \
  if (!var##_found) GTEST_SKIP() << feri::data::describe(item) << " is absent: run scripts/setup"; \
  const std::filesystem::path var = *var##_found
