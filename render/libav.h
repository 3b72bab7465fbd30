// What the video writers (render/video.cpp, render/image_sequence.cpp) and the reader
// (render/video_reader.cpp) share: libav's diagnostics kept for our messages, errors that
// name the file, and owning handles of libav's frames and packets. Internal to render/.
#pragma once

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavutil/frame.h>
}

#include <memory>
#include <string>

#include "render/video.h"

namespace feri::render::libav {

// libav's own log lines are kept (the last error-level line) and added to our exception
// messages instead of being printed. FERI_AV_LOG=1 prints everything.
void init_av();
std::string take_log();
std::string av_error(int err);

[[noreturn]] void fail(const std::string& path, const std::string& what);
void check(int err, const std::string& path, const std::string& what);
void validate_rate(const std::string& path, fap::Rational r);
AVRational av_rate(fap::Rational r);

struct FrameDeleter {
  void operator()(AVFrame* f) const { av_frame_free(&f); }
};
struct PacketDeleter {
  void operator()(AVPacket* p) const { av_packet_free(&p); }
};
using FramePtr = std::unique_ptr<AVFrame, FrameDeleter>;
using PacketPtr = std::unique_ptr<AVPacket, PacketDeleter>;

FramePtr make_frame();
PacketPtr make_packet();

}  // namespace feri::render::libav
