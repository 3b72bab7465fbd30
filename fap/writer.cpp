// The .fap writer: canonical 2.1 and the dialects the Xface and GRETA readers load.
#include <algorithm>
#include <charconv>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "fap/fap.h"

namespace fap {
namespace {
constexpr size_t kFlushAt = 1 << 20;

void put_int(std::string& b, int64_t v) {
  char t[24];
  auto [e, ec] = std::to_chars(t, t + sizeof t, v);
  b.append(t, e);
}

// Xface reads the name with `>>` into a 255-byte buffer: one token of at most 254 bytes,
// cut before a UTF-8 continuation byte so the name stays valid text.
std::string xface_name(const std::string& name) {
  size_t cut = std::min<size_t>(name.size(), 254);
  while (cut < name.size() && cut > 0 && (static_cast<unsigned char>(name[cut]) & 0xC0) == 0x80) --cut;
  std::string n = name.substr(0, cut);
  for (char& c : n)
    if (std::isspace(static_cast<unsigned char>(c))) c = '_';
  return n;
}
}  // namespace

Writer::Writer(std::FILE* out, Dialect dialect) : out_(out), dialect_(dialect) { buf_.reserve(kFlushAt + 4096); }

Writer::~Writer() {
  if (!buf_.empty()) std::fwrite(buf_.data(), 1, buf_.size(), out_);
}

void Writer::emit(std::string_view s) { buf_.append(s); }

void Writer::flush() {
  if (!buf_.empty() && std::fwrite(buf_.data(), 1, buf_.size(), out_) != buf_.size())
    throw std::runtime_error(std::string("write failed: ") + std::strerror(errno));
  buf_.clear();
  if (std::fflush(out_) != 0) throw std::runtime_error(std::string("write failed: ") + std::strerror(errno));
}

void Writer::header(const Header& h) {
  emit("2.1 ");
  std::string name = h.name.empty() ? "untitled" : h.name;
  if (dialect_ == Dialect::Xface) {
    std::string token = xface_name(name);
    name_changed_ = token != name;
    name = token;
  }
  emit(name);
  emit(" ");
  // Other readers take a decimal: a rate with no exact decimal (10/3) is written to 9 digits.
  std::string rate = format_rate(h.rate);
  if (rate.find('/') != std::string::npos) {
    char b[32];
    std::snprintf(b, sizeof b, "%.9g", h.rate.value());
    rate = b;
  }
  emit(rate);
  emit(" ");
  put_int(buf_, h.declared);
  emit("\n");
}

void Writer::frame(const Frame& in) {
  std::bitset<kNumFaps> mask = in.mask;
  if (dialect_ == Dialect::Greta && (mask[0] || mask[1])) {
    ++dropped_;
    mask.reset(0);
    mask.reset(1);
  }
  for (int i = 0; i < kNumFaps; ++i) {
    buf_ += mask[size_t(i)] ? '1' : '0';
    buf_ += ' ';
  }
  if (dialect_ == Dialect::Greta)
    buf_ += "0\n";
  else
    buf_.back() = '\n';
  put_int(buf_, next_number_++);
  auto field = [&](int v) {
    buf_ += ' ';
    put_int(buf_, v);
  };
  if (mask[0]) {
    const Viseme& v = in.viseme;
    for (int x : {v.select1, v.select2, v.blend, v.def}) field(x);
  }
  if (mask[1]) {
    const Expression& x = in.expression;
    for (int y : {x.select1, x.intensity1, x.select2, x.intensity2, x.init_face, x.def}) field(y);
  }
  for (int i = 2; i < kNumFaps; ++i) {
    if (!mask[size_t(i)]) continue;
    double v = in.v[size_t(i)];
    buf_ += ' ';
    if (v == std::trunc(v) && std::fabs(v) < 9e15) {
      put_int(buf_, int64_t(v));
    } else if (dialect_ == Dialect::Greta) {
      ++rounded_;
      put_int(buf_, int64_t(std::llround(v)));
    } else {
      char t[32];
      auto [e, ec] = std::to_chars(t, t + sizeof t, v);
      buf_.append(t, e);
    }
  }
  buf_ += '\n';
  if (buf_.size() >= kFlushAt) {
    if (std::fwrite(buf_.data(), 1, buf_.size(), out_) != buf_.size())
      throw std::runtime_error(std::string("write failed: ") + std::strerror(errno));
    buf_.clear();
  }
}

std::string write_string(const Stream& s, Dialect dialect) {
  char* mem = nullptr;
  size_t len = 0;
  std::FILE* f = open_memstream(&mem, &len);
  if (!f) throw std::runtime_error("open_memstream failed");
  {
    Writer w(f, dialect);
    w.header(s.header);
    for (const Frame& fr : s.frames) w.frame(fr);
    w.flush();
  }
  std::fclose(f);
  std::string out(mem, len);
  std::free(mem);
  return out;
}

}  // namespace fap
