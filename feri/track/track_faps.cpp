#include "feri/track/track_faps.h"

#include <filesystem>
#include <memory>

#include "feri/track/output.h"
#include "render/video.h"

namespace feri {
namespace {

// The overlay writer at the video's rate and size, drawing every tracked frame.
std::unique_ptr<render::VideoWriter> open_overlay(const std::string& video, const TrackFapsOptions& o,
                                                  TrackOptions& track) {
  render::VideoReader probe(video);
  render::VideoOptions vo;
  vo.rate = probe.rate();
  vo.preset = "veryfast";
  vo.fd = o.overlay_fd;
  std::unique_ptr<render::VideoWriter> overlay = render::open_video(o.overlay, probe.size(), vo);
  track.on_frame = [w = overlay.get()](int64_t, const cv::Mat& bgr, const TrackedFrame& f) {
    cv::Mat canvas = bgr.clone();
    draw_overlay(canvas, f);
    w->write(canvas);
  };
  return overlay;
}

void write_faps(fap::Sink& faps, const std::string& video, const TrackFapsOptions& o, const TrackedFaps& r) {
  fap::Header h;
  h.version = "2.1";
  h.name = o.name.empty() ? std::filesystem::path(video).stem().string() : o.name;
  h.rate = r.track.rate;
  h.rate_text = fap::format_rate(r.track.rate);
  h.declared = int64_t(r.encoded.frames.size());
  faps.header(h);
  for (const fap::Frame& f : r.encoded.frames) faps.frame(f);
  faps.flush();
}

}  // namespace

std::vector<FrameRange> lost_ranges(const Track& track) {
  std::vector<FrameRange> out;
  for (size_t i = 0; i < track.frames.size(); ++i) {
    if (track.frames[i].found) continue;
    if (!out.empty() && out.back().end == int64_t(i))
      ++out.back().end;
    else
      out.push_back({int64_t(i), int64_t(i) + 1});
  }
  return out;
}

std::string ranges_text(const std::vector<FrameRange>& ranges, size_t most) {
  std::string s = ranges.size() == 1 && ranges[0].end - ranges[0].first == 1 ? "frame " : "frames ";
  for (size_t k = 0; k < ranges.size() && k < most; ++k) {
    if (k) s += ", ";
    s += std::to_string(ranges[k].first);
    if (ranges[k].end - ranges[k].first > 1) s += "-" + std::to_string(ranges[k].end - 1);
  }
  if (ranges.size() > most) s += " and " + std::to_string(ranges.size() - most) + " more";
  return s;
}

TrackedFaps track_faps(const std::string& video, const render::LandmarkDetector& detector, fap::Sink& faps,
                       const TrackFapsOptions& options) {
  TrackOptions track = options.track;
  std::unique_ptr<render::VideoWriter> overlay;
  if (!options.overlay.empty()) overlay = open_overlay(video, options, track);

  TrackedFaps r;
  r.track = track_video(video, detector, track);
  r.encoded = encode_track(r.track, options.neutral);
  r.lost = lost_ranges(r.track);

  write_faps(faps, video, options, r);
  if (options.curves_file) {
    const std::string j = curves_json(r.track);
    if (std::fwrite(j.data(), 1, j.size(), options.curves_file) != j.size())
      throw TrackError(options.curves + ": cannot write the curves");
  }
  if (overlay) overlay->finish();
  return r;
}

}  // namespace feri
