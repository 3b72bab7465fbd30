#include "tools/eval_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "tools/atomic_output.h"
#include "tools/commands.h"

namespace feri::tools {
namespace {

struct Column {
  std::string name;
  std::function<double(const FrameScore&)> value;
};

std::vector<Column> columns() {
  auto field = [](double FrameScore::*f) { return [f](const FrameScore& s) { return s.*f; }; };
  std::vector<Column> c = {{"landmarks_iod_pct", field(&FrameScore::landmarks)}};
  for (size_t r = 0; r < kNumLandmarkRegions; ++r)
    c.push_back({std::string("landmarks_") + kLandmarkRegions[r].name + "_iod_pct",
                 [r](const FrameScore& s) { return s.landmark_regions[r]; }});
  for (auto [name, f] : {std::pair{"face_ssim", &FrameScore::face_ssim}, {"face_psnr", &FrameScore::face_psnr},
                         {"face_l1", &FrameScore::face_l1}, {"ssim_geo", &FrameScore::ssim_geometry},
                         {"ssim_feri", &FrameScore::ssim_wrinkles}, {"psnr_geo", &FrameScore::psnr_geometry},
                         {"psnr_feri", &FrameScore::psnr_wrinkles}})
    c.push_back({name, field(f)});
  return c;
}

std::string tsv(const Evaluation& ev) {
  const std::vector<Column> cols = columns();
  std::string s = "frame";
  for (const Column& c : cols) s += "\t" + c.name;
  s += '\n';
  auto row = [&](const std::string& label, const FrameScore& f) {
    s += label;
    for (const Column& c : cols) {
      const double v = c.value(f);
      char buf[32] = "";
      if (!std::isnan(v)) std::snprintf(buf, sizeof buf, "%.6g", v);
      s += std::string("\t") + buf;
    }
    s += '\n';
  };
  for (const FrameScore& f : ev.scores) row(std::to_string(f.frame), f);
  row("mean", ev.mean);
  return s;
}

std::string json_text(const Evaluation& ev) {
  const std::vector<Column> cols = columns();
  auto obj = [&](const FrameScore& f) {
    nlohmann::json j = nlohmann::json::object();
    for (const Column& c : cols) {
      const double v = c.value(f);
      j[c.name] = std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v);
    }
    return j;
  };
  nlohmann::json frames = nlohmann::json::array();
  for (const FrameScore& f : ev.scores) {
    nlohmann::json j = obj(f);
    j["frame"] = f.frame;
    frames.push_back(j);
  }
  nlohmann::json mean = obj(ev.mean);
  mean["frames"] = ev.frames();
  mean["wrinkles_better"] = ev.better;
  mean["landmark_frames"] = ev.landmark_frames;
  return nlohmann::json{{"frames", frames}, {"mean", mean}}.dump(1) + "\n";
}

const cv::Scalar kInk(40, 40, 40), kGrid(225, 225, 225), kBlue(180, 119, 31), kOrange(14, 127, 255);
constexpr int kWidth = 1200, kPanelH = 150, kLeft = 90, kRight = 20, kTop = 40, kBottom = 40;

void text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.45, cv::Scalar c = kInk) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
}

struct Series {
  std::string label;
  double FrameScore::*field;
  cv::Scalar colour;
};

void panel(cv::Mat& img, const Evaluation& ev, int top, const std::string& title, const std::vector<Series>& series) {
  const int h = kPanelH - 24, w = kWidth - kLeft - kRight;
  double lo = INFINITY, hi = -INFINITY;
  for (const Series& s : series)
    for (const FrameScore& f : ev.scores)
      if (!std::isnan(f.*s.field)) lo = std::min(lo, f.*s.field), hi = std::max(hi, f.*s.field);
  if (!(hi > lo)) lo = (std::isfinite(lo) ? lo : 0) - 0.5, hi = lo + 1;
  const int64_t f0 = ev.scores.front().frame, f1 = std::max(f0 + 1, ev.scores.back().frame);
  auto xof = [&](int64_t frame) { return kLeft + int(std::lround(double(frame - f0) * (w - 1) / double(f1 - f0))); };
  auto yof = [&](double v) { return top + int(std::lround((hi - v) / (hi - lo) * (h - 1))); };
  cv::rectangle(img, {kLeft, top}, {kLeft + w - 1, top + h - 1}, kGrid);
  int label_x = kLeft;
  for (const Series& s : series) {
    cv::Point prev(-1, -1);
    for (const FrameScore& f : ev.scores) {
      const double v = f.*s.field;
      if (std::isnan(v)) {
        prev = {-1, -1};
        continue;
      }
      const cv::Point p(xof(f.frame), yof(v));
      if (prev.x >= 0) cv::line(img, prev, p, s.colour, 1, cv::LINE_AA);
      prev = p;
    }
    const double m = ev.mean.*s.field;
    if (!std::isnan(m))
      for (int x = kLeft; x < kLeft + w; x += 12) cv::line(img, {x, yof(m)}, {std::min(x + 6, kLeft + w - 1), yof(m)}, s.colour, 2);
    char buf[96];
    std::snprintf(buf, sizeof buf, "%s (mean %.4g)", s.label.c_str(), m);
    text(img, buf, {label_x + 300, top - 6}, 0.45, s.colour);
    label_x += 330;
  }
  text(img, title, {kLeft, top - 6}, 0.5);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", hi);
  text(img, buf, {8, top + 12}, 0.4);
  std::snprintf(buf, sizeof buf, "%.4g", lo);
  text(img, buf, {8, top + h - 2}, 0.4);
}

}  // namespace

void write_eval_table(const std::string& path, const Evaluation& ev) {
  const bool json = path.size() >= 5 && path.compare(path.size() - 5, 5, ".json") == 0;
  const std::string s = json ? json_text(ev) : tsv(ev);
  AtomicOutput out(path);
  if (std::fwrite(s.data(), 1, s.size(), out.file()) != s.size()) throw Failure(path + ": write failed");
  out.commit();
}

cv::Mat eval_plot(const Evaluation& ev, const std::string& title) {
  const int panels = 3;
  cv::Mat img(kTop + panels * kPanelH + kBottom, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  text(img, title, {10, 22}, 0.55);
  int top = kTop + 20;
  panel(img, ev, top, "landmark distance, % IOD", {{"real vs render", &FrameScore::landmarks, kBlue}});
  top += kPanelH;
  panel(img, ev, top, "wrinkle-region SSIM",
        {{"geometry", &FrameScore::ssim_geometry, kBlue}, {"with wrinkles", &FrameScore::ssim_wrinkles, kOrange}});
  top += kPanelH;
  panel(img, ev, top, "face-region SSIM", {{"with wrinkles", &FrameScore::face_ssim, kBlue}});
  const int axis_y = top + kPanelH - 24;
  const int64_t f0 = ev.scores.front().frame, f1 = ev.scores.back().frame;
  text(img, std::to_string(f0), {kLeft, axis_y + 16}, 0.4);
  text(img, std::to_string(f1), {kWidth - kRight - 40, axis_y + 16}, 0.4);
  text(img, "frame", {kWidth / 2 - 20, axis_y + 16}, 0.45);
  return img;
}

}  // namespace feri::tools
