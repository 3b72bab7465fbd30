#include "tools/photo_input.h"

#include <filesystem>

#include "feri/track/neutral_frame.h"
#include "feri/track/track.h"
#include "render/image_io.h"
#include "render/photo.h"
#include "render/video.h"
#include "tools/commands.h"
#include "tools/input_file.h"

namespace feri::tools {
namespace fs = std::filesystem;
namespace {

int64_t parse_frame(const std::string& path, const std::string& frame) {
  try {
    size_t used = 0;
    const int64_t n = std::stoll(frame, &used);
    if (used == frame.size() && n >= 0) return n;
  } catch (const std::exception&) {
  }
  throw Failure(path + ": --frame: expected a frame number (0-based) or 'auto', got '" + frame + "'", 2);
}


PhotoInput read_file(const std::string& path, const std::string& frame, const render::LandmarkDetector& detector) {
  PhotoInput in;
  std::error_code ec;
  in.photo.path = fs::absolute(path, ec);
  if (ec) in.photo.path = path;
  const bool by_number = !frame.empty() && frame != "auto";
  if (!fs::is_regular_file(path, ec) || render::is_still_image(path)) {
    in.bgr = render::read_image_bgr8(path);  // also the error for a missing file or a folder
  } else {
    // Not a still image: a video, or a file that neither reader takes (VideoReader says why).
    int64_t n = by_number ? parse_frame(path, frame) : -1;
    if (n < 0) n = choose_neutral_frame(track_video(path, detector));
    in.bgr = render::read_video_frame(path, n);
    in.photo.frame = n;
  }
  in.photo.hash = render::hash_file(path);
  return in;
}

}  // namespace

PhotoInput read_photo_input(const std::string& path, const std::string& frame, const render::LandmarkDetector& detector) {
  if (path != "-") return read_file(path, frame, detector);
  // The render reads the photo again from the face model's path: the copy of standard input
  // lives as long as the process (and a second "-" is the same photo).
  static const InputFile spool(path);
  try {
    return read_file(spool.path(), frame, detector);
  } catch (const Failure& e) {
    throw Failure(spool.user_message(e.what()), e.code);
  } catch (const std::exception& e) {
    throw Failure(spool.user_message(e.what()));
  }
}

}  // namespace feri::tools
