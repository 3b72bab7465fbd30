// feri plot: FAP curves over time as a PNG, one panel per FAP on a shared time axis.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "tools/atomic_output.h"
#include "tools/commands.h"
#include "tools/fap_input.h"
#include "tools/png.h"

namespace feri::tools {
namespace {

constexpr int kMaxPanels = 16;
constexpr int kWidth = 1200, kPanelH = 90, kLeft = 250, kRight = 20, kTop = 40, kBottom = 40;

const cv::Scalar kInk(40, 40, 40), kGrid(225, 225, 225), kMasked(235, 235, 250);
const cv::Scalar kColours[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44}, {40, 39, 214},
                               {189, 103, 148}, {75, 86, 140}, {194, 119, 227}, {34, 189, 188}};

std::vector<int> parse_list(const std::string& s) {
  std::vector<int> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    int n = fap::find_fap(item);
    if (n < 1) throw Failure("--faps: '" + item + "' is not a FAP number (1..68) or name", 2);
    out.push_back(n);
  }
  return out;
}

void text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.45, cv::Scalar c = kInk) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
}

}  // namespace

Action setup_plot(CLI::App& app) {
  struct Opts {
    std::string in, out, faps, policy = "hold";
  };
  auto o = std::make_shared<Opts>();
  app.add_option("file", o->in, "FAP file ('-' reads standard input)")->required();
  app.add_option("-o,--output", o->out, "PNG picture to write")->required();
  app.add_option("--faps", o->faps, "FAPs to draw, by number or name (3,4,open_jaw; 1 and 2 draw the viseme blend and expression intensity); default: those that move, up to 16");
  app.add_option("--policy", o->policy,
                 "How frames that do not transmit a FAP are drawn: " + choice_help(fap::policy_table()) + "; default hold")
      ->check(CLI::IsMember(choice_names(fap::policy_table())));
  return [o] {
    fap::Source r = open_fap(o->in);
    fap::Resolver resolver(fap::parse_policy(o->policy));
    std::vector<std::array<float, fap::kNumFaps>> values;  // resolved, per frame
    std::vector<std::bitset<fap::kNumFaps>> masks;
    fap::Frame f;
    while (r.next(f)) {
      fap::Frame g = resolver.resolve(f);
      std::array<float, fap::kNumFaps> v;
      for (int i = 0; i < fap::kNumFaps; ++i) v[size_t(i)] = float(g.v[size_t(i)]);
      // FAP 1 and 2 are drawn by their weights: the viseme blend and the first intensity.
      v[0] = float(g.viseme.blend);
      v[1] = float(g.expression.intensity1);
      values.push_back(v);
      masks.push_back(f.mask);
    }
    std::vector<int> faps = o->faps.empty() ? std::vector<int>{} : parse_list(o->faps);
    if (faps.empty()) {
      for (int n = 1; n <= fap::kNumFaps && int(faps.size()) < kMaxPanels; ++n)
        if (std::any_of(values.begin(), values.end(), [&](auto& v) { return v[size_t(n - 1)] != 0; })) faps.push_back(n);
      if (faps.empty()) std::fprintf(stderr, "feri: warning: %s: no FAP moves; the plot is empty\n", r.file().c_str());
    }
    if (int(faps.size()) > kMaxPanels) throw Failure("--faps: at most 16 FAPs fit in one picture", 2);
    const int n = int(values.size());
    const int panels = std::max<int>(1, int(faps.size()));
    cv::Mat img(kTop + panels * kPanelH + kBottom, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
    const int plot_w = kWidth - kLeft - kRight;
    const double seconds = n / r.header().rate.value();
    text(img, r.file() + "  (" + std::to_string(n) + " frames, " + fap::format_rate(r.header().rate) + " fps, policy " +
                  o->policy + ")",
         {10, 25}, 0.55);
    auto xof = [&](int frame) { return kLeft + (n > 1 ? int(std::lround(double(frame) * (plot_w - 1) / (n - 1))) : 0); };
    for (int p = 0; p < int(faps.size()); ++p) {
      const int fapn = faps[size_t(p)], idx = fapn - 1;
      const int top = kTop + p * kPanelH, h = kPanelH - 14;
      float lo = 0, hi = 0;
      for (auto& v : values) lo = std::min(lo, v[size_t(idx)]), hi = std::max(hi, v[size_t(idx)]);
      if (hi == lo) hi = lo + 1;
      auto yof = [&](float v) { return top + int(std::lround((hi - v) / (hi - lo) * (h - 1))); };
      cv::rectangle(img, {kLeft, top}, {kLeft + plot_w - 1, top + h - 1}, kGrid);
      // Shade frames where the file does not transmit the FAP (the policy filled them).
      for (int i = 0; i < n; ++i)
        if (!masks[size_t(i)][size_t(idx)]) cv::line(img, {xof(i), top + 1}, {xof(i), top + h - 2}, kMasked);
      if (lo < 0 && hi > 0) cv::line(img, {kLeft, yof(0)}, {kLeft + plot_w - 1, yof(0)}, kGrid);
      const cv::Scalar c = kColours[p % 8];
      // Per pixel column: min..max envelope, so long files stay readable.
      int prev_x = -1, prev_y = 0;
      for (int i = 0; i < n;) {
        int x = xof(i);
        float mn = values[size_t(i)][size_t(idx)], mx = mn;
        int j = i;
        while (j < n && xof(j) == x) mn = std::min(mn, values[size_t(j)][size_t(idx)]), mx = std::max(mx, values[size_t(j)][size_t(idx)]), ++j;
        if (prev_x >= 0) cv::line(img, {prev_x, prev_y}, {x, yof(values[size_t(i)][size_t(idx)])}, c, 1, cv::LINE_AA);
        if (mn != mx) cv::line(img, {x, yof(mn)}, {x, yof(mx)}, c, 1);
        prev_x = x;
        prev_y = yof(values[size_t(j - 1)][size_t(idx)]);
        i = j;
      }
      const fap::FapInfo& fi = fap::fap_info(fapn);
      text(img, std::to_string(fapn) + " " + fi.name, {10, top + 18}, 0.45, c);
      text(img, fapn == fap::kViseme ? "viseme_blend" : fapn == fap::kExpression ? "expression_intensity1" : std::string("unit ") + fap::unit_name(fi.unit), {10, top + 36}, 0.4);
      auto right_aligned = [&](const std::string& s, int y) {
        int base = 0;
        int w = cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &base).width;
        text(img, s, {kLeft - 6 - w, y}, 0.4);
      };
      right_aligned(fap::format_g(hi), top + 12);
      right_aligned(fap::format_g(lo), top + h - 2);
    }
    // Time axis: about 10 ticks at round seconds.
    const int axis_y = kTop + panels * kPanelH;
    double step = std::max(0.001, std::pow(10.0, std::floor(std::log10(std::max(seconds, 1e-3) / 10))));
    while (seconds / step > 12) step *= 2;
    for (double t = 0; t <= seconds + 1e-9 && n > 1; t += step) {
      int x = kLeft + int(std::lround(t / seconds * (plot_w - 1)));
      cv::line(img, {x, axis_y - 8}, {x, axis_y - 2}, kInk);
      text(img, fap::format_g(t), {x - 8, axis_y + 12}, 0.4);
    }
    text(img, "time (s)", {kLeft + plot_w / 2 - 30, axis_y + 32}, 0.45);
    std::vector<uint8_t> png = encode_png(img);
    AtomicOutput out(o->out);
    if (std::fwrite(png.data(), 1, png.size(), out.file()) != png.size()) throw Failure(o->out + ": write failed");
    out.commit();
    std::fprintf(stderr, "feri: wrote %s (%d FAPs, %d frames)\n", o->out.c_str(), int(faps.size()), n);
    return 0;
  };
}

}  // namespace feri::tools
