#include "render/libav.h"

extern "C" {
#include <libavutil/avutil.h>
}

#include <cstdarg>
#include <cstdint>
#include <cstdlib>
#include <mutex>

namespace feri::render::libav {
namespace {

std::mutex g_log_mutex;
std::string g_last_log;

void av_log_capture(void* avcl, int level, const char* fmt, va_list vl) {
  static const bool verbose = std::getenv("FERI_AV_LOG") != nullptr;
  if (verbose) {
    av_log_default_callback(avcl, level, fmt, vl);
    return;
  }
  if (level > AV_LOG_ERROR) return;
  char line[1024];
  int prefix = 1;
  av_log_format_line2(avcl, level, fmt, vl, line, sizeof line, &prefix);
  std::string s(line);
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  // "[libx264 @ 0x55d0c8a4] Error ..." -> "libx264: Error ..."
  if (s.size() > 1 && s[0] == '[') {
    size_t at = s.find(" @ "), close = s.find("] ");
    if (at != std::string::npos && close != std::string::npos && at < close)
      s = s.substr(1, at - 1) + ": " + s.substr(close + 2);
  }
  if (s.empty()) return;
  std::lock_guard lk(g_log_mutex);
  g_last_log = s;
}

}  // namespace

void init_av() {
  static std::once_flag once;
  std::call_once(once, [] { av_log_set_callback(av_log_capture); });
}

std::string take_log() {
  std::lock_guard lk(g_log_mutex);
  std::string s;
  std::swap(s, g_last_log);
  return s;
}

std::string av_error(int err) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(err, buf, sizeof buf);
  std::string s = buf;
  std::string log = take_log();
  if (!log.empty() && log.find(s) == std::string::npos) s += " (" + log + ")";
  return s;
}

[[noreturn]] void fail(const std::string& path, const std::string& what) { throw VideoError(path + ": " + what); }
void check(int err, const std::string& path, const std::string& what) {
  if (err < 0) fail(path, what + ": " + av_error(err));
}

void validate_rate(const std::string& path, fap::Rational r) {
  if (r.num <= 0 || r.den <= 0 || r.num > INT32_MAX || r.den > INT32_MAX)
    fail(path, "invalid frame rate " + std::to_string(r.num) + "/" + std::to_string(r.den));
}

AVRational av_rate(fap::Rational r) {
  AVRational q{int(r.num), int(r.den)};
  av_reduce(&q.num, &q.den, q.num, q.den, INT32_MAX);
  return q;
}

FramePtr make_frame() {
  FramePtr f(av_frame_alloc());
  if (!f) throw std::bad_alloc();
  return f;
}
PacketPtr make_packet() {
  PacketPtr p(av_packet_alloc());
  if (!p) throw std::bad_alloc();
  return p;
}

}  // namespace feri::render::libav
