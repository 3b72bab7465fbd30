#include "feri/track/output.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace feri {

using render::kCurves;
using render::kNumCurves;

std::string curves_json(const Track& track) {
  using nlohmann::json;
  auto r2 = [](float v) { return std::round(double(v) * 100) / 100; };
  json j;
  j["format"] = "feri-curves";
  j["version"] = 1;
  j["source"] = track.source;
  j["rate"] = {{"num", track.rate.num}, {"den", track.rate.den}};
  j["width"] = track.size.width;
  j["height"] = track.size.height;
  j["coordinates"] = "image pixels, x right, y down, pixel centres at integers";
  json names = json::array();
  for (const render::CurveInfo& c : kCurves) names.push_back({{"name", c.name}, {"samples", c.samples}});
  j["curves"] = names;
  json frames = json::array();
  for (size_t i = 0; i < track.frames.size(); ++i) {
    const TrackedFrame& f = track.frames[i];
    json fr = {{"frame", i}, {"found", f.found}};
    if (f.found) {
      json cs = json::object();
      for (int c = 0; c < kNumCurves; ++c) {
        json pts = json::array();
        for (cv::Point2f p : f.curves[size_t(c)]) pts.push_back({r2(p.x), r2(p.y)});
        cs[kCurves[size_t(c)].name] = std::move(pts);
      }
      fr["curves"] = std::move(cs);
      json lm = json::array();
      for (cv::Point2f p : f.landmarks) lm.push_back({r2(p.x), r2(p.y)});
      fr["landmarks"] = std::move(lm);
      fr["pose"] = {{"pitch", f.pose.pitch}, {"yaw", f.pose.yaw}, {"roll", f.pose.roll}};
    }
    frames.push_back(std::move(fr));
  }
  j["frames"] = std::move(frames);
  return j.dump();
}

void draw_overlay(cv::Mat& bgr, const TrackedFrame& f) {
  if (!f.found) {
    cv::putText(bgr, "no face", {8, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.7, {0, 0, 255}, 2, cv::LINE_AA);
    return;
  }
  for (int c = 0; c < kNumCurves; ++c) {
    std::vector<cv::Point> poly;
    for (cv::Point2f p : f.curves[size_t(c)]) poly.emplace_back(int(std::lround(p.x)), int(std::lround(p.y)));
    cv::polylines(bgr, poly, true, render::curve_colour(c), 1, cv::LINE_AA);
  }
  for (cv::Point2f p : f.landmarks) cv::circle(bgr, cv::Point(int(std::lround(p.x)), int(std::lround(p.y))), 1, {0, 255, 0}, -1);
  if (f.detected) cv::putText(bgr, "detect", {8, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 255, 0}, 1, cv::LINE_AA);
}

}  // namespace feri
