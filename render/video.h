// Video output and input on libav (libavformat, libavcodec, libswscale, libswresample) and
// OpenImageIO for frame sequences.
//
// Writers are registered in a small table of implementations by output kind (video_kinds()):
//   h264  .mp4   H.264 (libx264) in MP4, yuv420p; crf and preset options. Odd widths or
//                heights are padded to even by repeating the last column/row (the stream is
//                then one pixel wider/taller; coded_size() says so).
//   ffv1  .mkv   FFV1 (level 3) in Matroska, bgr0: lossless, decodes to the exact BGR frames.
//   h264-mkv     H.264 in Matroska (by kind only: .mkv alone is ffv1).
//   ts    .ts    H.264 in MPEG-TS.
//   y4m   .y4m   raw YUV 4:4:4 (BT.601, limited range) in YUV4MPEG2, no sound.
//   The Matroska, MPEG-TS and YUV4MPEG2 kinds stream: they can be written to a pipe
//   (VideoOptions::fd on standard output); MP4 needs a file it can seek in.
//   png   .png   numbered 8-bit RGB PNG files.
//   exr   .exr   numbered half-float RGB OpenEXR files, linear light (sRGB decoded).
// Frame sequences: a path with a printf-style "%d"/"%0Nd" is the pattern; otherwise
// "_%06d" goes before the extension (out.png -> out_000000.png, out_000001.png, ...). Frame
// numbers start at 0, as FAP frame numbers do.
//
// The frame rate is exact (30000/1001 stays 30000/1001: time base 1001/30000). An optional
// sound track (any file libav reads) is decoded, resampled with libswresample and encoded
// as AAC into MP4 or MKV; if sound and video lengths differ by more than a frame, warn() is
// called. All errors are VideoError exceptions whose message names the file.
//
// Nothing half-written is left behind: the file (or every frame file, written under a
// ".part" name and renamed by finish()) is removed when the writer is destroyed without a
// successful finish(), or when opening fails. Callers that need atomicity across signals
// (the feri command) give the descriptor of their own temporary file (VideoOptions::fd).
#pragma once

#include "fap/fap.h"

#include <opencv2/core.hpp>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>

namespace feri::render {

struct VideoError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct VideoOptions {
  ::fap::Rational rate{25, 1};
  std::string kind;               // a video_kinds() name; empty: chosen by the path's extension
  int crf = 18;                   // h264: constant rate factor, 0 (lossless) .. 51
  std::string preset = "medium";  // h264: x264 preset (ultrafast .. placebo)
  // Further encoder options (AVOptions of the codec, e.g. {"tune", "film"}); an option the
  // encoder does not know is an error.
  std::map<std::string, std::string> codec_options;
  std::string audio;              // sound file to mux as AAC (h264 and ffv1 kinds only)
  int64_t audio_bitrate = 128000;
  int threads = 0;                // encoder threads, 0 = libav's choice
  // Write into this open descriptor (the caller's unnamed temporary file, or standard output)
  // instead of creating the file: messages still name the path, and nothing is removed on
  // failure (the caller owns the file). Video kinds only, not frame sequences.
  int fd = -1;
  // Non-fatal problems (sound length). Default: "feri: warning: ..." on stderr.
  std::function<void(const std::string&)> warn;
};

class VideoWriter {
 public:
  virtual ~VideoWriter() = default;
  // Appends one frame: CV_8UC3 (BGR) of the size the writer was opened with.
  virtual void write(const cv::Mat& bgr) = 0;
  // Flushes the encoders, writes the trailer and closes (renames frame files). After this
  // the output is complete. Throws VideoError (and removes the output) on failure.
  virtual void finish() = 0;
  int64_t frames() const { return frames_; }
  cv::Size size() const { return size_; }
  virtual cv::Size coded_size() const { return size_; }
  const std::string& path() const { return path_; }

 protected:
  VideoWriter(std::string path, cv::Size size) : path_(std::move(path)), size_(size) {}
  void check_frame(const cv::Mat& bgr) const;
  std::string path_;
  cv::Size size_;
  int64_t frames_ = 0;
};

struct VideoKind {
  const char* name;       // "h264"
  const char* extension;  // ".mp4"
  const char* summary;    // "H.264 (libx264) in MP4"
  bool audio;             // can carry a sound track
  bool sequence;          // one file per frame (made atomic by the writer itself, file by file)
  std::unique_ptr<VideoWriter> (*open)(const std::string& path, cv::Size size, const VideoOptions& options);
};
std::span<const VideoKind> video_kinds();
// The kind named `name`, or (empty name) the one for the path's extension; throws
// VideoError listing the known kinds otherwise.
const VideoKind& video_kind(const std::string& path, const std::string& name = "");

// Opens a writer for `size` frames (each side 1..16384). The encoder is configured and
// checked before the output file is created.
std::unique_ptr<VideoWriter> open_video(const std::string& path, cv::Size size, const VideoOptions& options = {});

// A small decoder: frames to BGR, for tests, round trips and performer videos.
class VideoReader {
 public:
  // "-" reads standard input (once: a pipe cannot be opened twice). Throws VideoError naming
  // the file.
  explicit VideoReader(const std::string& path);
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;

  // Decodes the next frame into `bgr` (CV_8UC3). Returns false at the end of the stream.
  bool read(cv::Mat& bgr);

  cv::Size size() const;
  ::fap::Rational rate() const;          // the stream's average frame rate, exact
  int64_t frame_count() const;         // as the container states it; -1 if unknown
  double duration() const;             // video stream duration in seconds; <0 if unknown
  std::string codec() const;           // "h264", "ffv1", ...
  std::string pixel_format() const;    // "yuv420p", "bgr0", ...

  struct Audio {
    bool present = false;
    std::string codec;                 // "aac"
    int sample_rate = 0;
    int channels = 0;
    double duration = -1;              // seconds, from the container
  };
  Audio audio() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace feri::render
