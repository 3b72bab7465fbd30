// `feri batch`'s manifest checked in full before any job runs: the rows parsed
// (feri/batch/manifest.h), every path resolved against the manifest's folder, the FAP files
// opened, the faces and option files found, the options parsed as render parses them, the
// output kinds known and no output named twice. Each problem names its line.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "feri/batch/manifest.h"
#include "tools/render_job.h"

namespace feri::tools {

struct PlannedJob {
  batch::Job job;   // as written in the manifest
  RenderArgs args;  // fap, output, faces (models), photos and option files: absolute paths
  bool sequence = false;  // the output is a frame sequence (png, exr)
  int64_t declared_frames = 0;  // the FAP header's count (0: not declared)
};

struct BatchPlan {
  std::filesystem::path manifest;  // absolute; for standard input ("-"), WORKING-FOLDER/stdin
  bool from_stdin = false;
  std::vector<PlannedJob> jobs;
  std::vector<batch::ManifestError> errors;
};

// Throws Failure when the manifest cannot be read; bad rows go to errors.
BatchPlan plan_batch(const std::filesystem::path& manifest);

}  // namespace feri::tools
