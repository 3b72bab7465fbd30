// A progress bar for long commands on standard error, redrawn in place; silent when
// standard error is not a terminal (unless forced).
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace feri::tools {

// "[#####.....]  1234/4800 frames  210 fps  0:17 left" on standard error, redrawn in place
// (another unit, such as "jobs", shows its rate per second: "jobs/s").
class ProgressBar {
 public:
  explicit ProgressBar(bool on, std::string unit = "frames")
      : on_(on), unit_(std::move(unit)), rate_(unit_ == "frames" ? "fps" : unit_ + "/s"),
        t0_(std::chrono::steady_clock::now()) {}
  void update(int64_t done, int64_t total) {
    if (!on_) return;
    const auto now = std::chrono::steady_clock::now();
    if (done != total && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    const double s = std::chrono::duration<double>(now - t0_).count();
    const double fps = s > 0 ? double(done) / s : 0;
    char line[160];
    if (total > 0) {
      constexpr int kWidth = 30;
      const int fill = int(std::min<int64_t>(kWidth, done * kWidth / total));
      std::string bar(size_t(fill), '#');
      bar.append(size_t(kWidth - fill), '.');
      const double left = fps > 0 ? double(total - done) / fps : 0;
      std::snprintf(line, sizeof line, "\r[%s] %lld/%lld %s  %.*f %s  %d:%02d left ", bar.c_str(),
                    static_cast<long long>(done), static_cast<long long>(total), unit_.c_str(), fps < 10 ? 2 : 0, fps,
                    rate_.c_str(), int(left) / 60, int(left) % 60);
    } else {
      std::snprintf(line, sizeof line, "\r%lld %s  %.*f %s ", static_cast<long long>(done), unit_.c_str(), fps < 10 ? 2 : 0, fps,
                    rate_.c_str());
    }
    std::fputs(line, stderr);
    drawn_ = true;
  }
  // Clears the bar's line, so that a message can be printed; the next update redraws it.
  void clear() {
    if (drawn_) std::fputs("\r\033[K", stderr);
    drawn_ = false;
    last_ = {};
  }
  void end() {
    if (drawn_) std::fputs("\n", stderr);
    drawn_ = false;
  }

 private:
  bool on_, drawn_ = false;
  std::string unit_, rate_;
  std::chrono::steady_clock::time_point t0_, last_{};
};

}  // namespace feri::tools
