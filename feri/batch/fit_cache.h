// Fitted faces shared by every job and every shard of a batch: a folder of face models
// named by the photo's hash (and the frame, for a video). Processes on one file system
// take turns through a lock file per photo, so each photo is fitted once and every shard
// renders with the same model.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include "render/face_model.h"

namespace feri::batch {

// Runs fn() holding an exclusive flock(2) on lock_path (created when missing). flock
// serialises threads too, as each call opens the file anew.
void with_file_lock(const std::filesystem::path& lock_path, const std::function<void()>& fn);

// The model of `photo` (frame: "", "auto" or a number, as render's --frame) from `dir`:
// fitted by fit() and stored when missing or made with another mesh template. Returned as
// read back from the file (positions rounded as stored), so that the first render equals
// every later one, with its photo path set to `photo`.
render::FaceModel cached_fit(const std::filesystem::path& dir, const std::filesystem::path& photo,
                             const std::string& frame, const std::function<render::FaceModel()>& fit);

}  // namespace feri::batch
