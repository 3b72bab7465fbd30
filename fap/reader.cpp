// The ASCII .fap reader: a streaming, hand-written scanner (spec/fap-format.md).
// It holds one buffer of the file at a time, never the frame count the header declares.
// Speed matters: lines are found with memchr, lines of the common shapes go through
// line_scan.h, and only decimals go through std::from_chars.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <bit>
#include <type_traits>
#include <vector>

#include "fap/fap.h"
#include "fap/line_scan.h"

namespace fap {
namespace {

constexpr size_t kChunk = 1 << 20;           // read size
constexpr size_t kMaxLine = 16 << 20;        // longer lines are refused as binary data
constexpr int kMaxWarningsPerCode = 10;      // then one summary line per code
constexpr double kInt32Min = -2147483648.0, kInt32Max = 2147483647.0;

inline bool is_space(char c) { return c == ' ' || c == '\t'; }
inline bool is_digit(char c) { return unsigned(c - '0') < 10u; }

// A printable rendering of a token for messages (binary bytes as \xNN, long tokens cut).
std::string show(const char* b, const char* e) {
  std::string s;
  for (const char* p = b; p < e && s.size() < 40; ++p) {
    unsigned char c = static_cast<unsigned char>(*p);
    if (c >= 0x20 && c < 0x7f) {
      s += char(c);
    } else {
      char x[8];
      std::snprintf(x, sizeof x, "\\x%02X", c);
      s += x;
    }
  }
  if (e - b > 40) s += "...";
  return s;
}

}  // namespace

struct Reader::Impl {
  // source
  int fd = -1;
  bool own_fd = false;
  bool eof = false;
  std::vector<char> storage;  // file mode buffer
  const char* data = nullptr;
  size_t size = 0;  // bytes valid in data
  size_t pos = 0;   // start of the unread part
  const char* next_lf = nullptr;  // cached: first '\n' at or after pos (or data+size: none)
  const char* next_cr = nullptr;  // the same for '\r' (most files have none: one search)

  std::string file;
  ReadOptions opt;
  Header header;
  int64_t line_no = 0;            // number of the current line
  const char* line_begin = nullptr;
  int64_t frames = 0;
  int64_t warnings = 0;
  int64_t last_number = 0;
  int64_t warn_count[16] = {};
  bool done = false;

  ~Impl() {
    if (own_fd && fd >= 0) ::close(fd);
  }

  // --- diagnostics -------------------------------------------------------------------
  // A diagnostic at `at` on the current line, or about line `line` as a whole.
  Diagnostic diagnostic(const char* code, std::string msg, const char* at, int64_t line) const {
    Diagnostic d;
    d.file = file;
    d.line = line >= 0 ? line : line_no;
    d.column = (at && line_begin && line < 0) ? (at - line_begin) + 1 : 0;
    d.code = code;
    d.message = std::move(msg);
    return d;
  }

  [[noreturn]] void fail(const char* code, std::string msg, const char* at = nullptr, int64_t line = -1) {
    throw ParseError(diagnostic(code, std::move(msg), at, line));
  }

  // A tolerated deviation: a warning (lenient) or an error (strict). Past the first few of
  // its code a warning is only counted: `message` (a string, or a callable that makes one)
  // is built only for a deviation that is shown.
  template <class Message>
  void deviation(int code, Message&& message, const char* at = nullptr, int64_t line = -1) {
    if (counted(code)) {
      if constexpr (std::is_invocable_v<Message>)
        report(code, message(), at, line);
      else
        report(code, std::string(message), at, line);
    }
  }

  // Counts one deviation; true when it is to be reported (always in strict mode).
  bool counted(int code) {
    if (opt.strict) return true;
    ++warnings;
    return ++warn_count[code] <= kMaxWarningsPerCode;
  }

  // Counts n deviations of one code that are not shown (a bulk counted()).
  void count_unshown(int code, int n) {
    warnings += n;
    warn_count[code] += n;
  }

  void report(int code, std::string msg, const char* at, int64_t line) {
    char c[8];
    std::snprintf(c, sizeof c, "W%02d", code);
    if (opt.strict) fail(c, std::move(msg) + " (strict mode)", at, line);
    Diagnostic d = diagnostic(c, std::move(msg), at, line);
    if (warn_count[code] == kMaxWarningsPerCode) d.message += " (further warnings like this are counted, not shown)";
    if (opt.on_warning)
      opt.on_warning(d);
    else
      std::fprintf(stderr, "%s\n", d.str(false).c_str());
  }

  // --- input -------------------------------------------------------------------------
  // Reads more bytes, keeping [pos, size). Returns false at end of file.
  bool refill() {
    if (eof) return false;
    if (pos > 0) {
      std::memmove(storage.data(), storage.data() + pos, size - pos);
      size -= pos;
      pos = 0;
    }
    if (storage.size() - size < kChunk / 2) {
      if (storage.size() >= kMaxLine) fail("E13", "a line longer than 16 MiB: this is not a text .fap file", nullptr, line_no + 1);
      storage.resize(storage.size() * 2);
    }
    ssize_t n;
    do {
      n = ::read(fd, storage.data() + size, storage.size() - size);
    } while (n < 0 && errno == EINTR);
    if (n < 0) fail("E00", std::string("cannot read: ") + std::strerror(errno), nullptr, 0);
    if (n == 0) eof = true;
    size += size_t(n);
    data = storage.data();
    next_lf = next_cr = nullptr;
    return n > 0;
  }

  // The next physical line (LF, CRLF or CR ends), without its end. False at end of file.
  bool raw_line(const char*& b, const char*& e) {
    for (;;) {
      const char* p = data + pos;
      const char* end = data + size;
      if (!next_lf || next_lf < p) {
        const void* f = std::memchr(p, '\n', size_t(end - p));
        next_lf = f ? static_cast<const char*>(f) : end;
      }
      const char* lf = next_lf;
      if (!next_cr || next_cr < p) {
        const void* f = std::memchr(p, '\r', size_t(end - p));
        next_cr = f ? static_cast<const char*>(f) : end;
      }
      const char* cr = next_cr < lf ? next_cr : nullptr;
      if (cr && (cr + 1 < end || eof)) {  // CR or CRLF: need the byte after CR to know which
        b = p;
        e = cr;
        pos = size_t(cr - data) + ((cr + 1 < end && cr[1] == '\n') ? 2 : 1);
        break;
      }
      if (!cr && lf < end) {
        b = p;
        e = lf;
        pos = size_t(lf - data) + 1;
        break;
      }
      if (eof) {
        if (p == end) return false;
        b = p;  // last line without an end
        e = end;
        pos = size;
        break;
      }
      refill();
    }
    ++line_no;
    line_begin = b;
    return true;
  }

  // The next line holding something other than blanks and comments.
  bool content_line(const char*& b, const char*& e) {
    while (raw_line(b, e)) {
      const char* p = b;
      while (p < e && is_space(*p)) ++p;
      if (p < e && *p != '#') return true;
    }
    return false;
  }

  // --- header ------------------------------------------------------------------------
  void read_header() {
    const char *b, *e;
    if (!content_line(b, e)) fail("E01", "empty file: expected a header line '<version> <name> <fps> <frames>'", nullptr, 0);
    if (line_no == 1 && e - b >= 3 && std::memcmp(b, "\xEF\xBB\xBF", 3) == 0) {
      deviation(8, "UTF-8 byte order mark before the header", b);
      b += 3;
      line_begin = b;
    }
    for (const char* p = b; p < e; ++p) {
      unsigned char c = static_cast<unsigned char>(*p);
      if ((c < 0x20 && c != '\t') || c == 0x7f)
        fail("E12", "binary data in the header line (byte " + show(p, p + 1) + "): this is not a text .fap file", p);
    }
    // A comment starts at a '#' at the line start or after a blank (names may hold '#').
    for (const char* p = b; p < e; ++p)
      if (*p == '#' && (p == b || is_space(p[-1]))) {
        e = p;
        break;
      }
    std::vector<std::pair<const char*, const char*>> tok;
    for (const char* p = b; p < e;) {
      while (p < e && is_space(*p)) ++p;
      if (p == e) break;
      const char* s = p;
      while (p < e && !is_space(*p)) ++p;
      tok.emplace_back(s, p);
    }
    auto text = [](std::pair<const char*, const char*> t) { return std::string_view(t.first, size_t(t.second - t.first)); };
    if (tok.size() >= 68 && std::all_of(tok.begin(), tok.end(), [&](auto t) { return text(t) == "0" || text(t) == "1"; }))
      fail("E02", "the file has no header line: the first line looks like a mask line", b);
    if (tok.size() < 3)
      fail("E02", "header needs '<version> <name> <fps> <frames>', found " + std::to_string(tok.size()) +
                      " field(s): the frame rate or the frame count is missing", e);
    header.version = std::string(text(tok[0]));
    {
      double v;
      auto [pp, ec] = std::from_chars(tok[0].first, tok[0].second, v);
      if (ec != std::errc() || pp != tok[0].second)
        fail("E02", "header: expected a version number such as 2.1, found '" + show(tok[0].first, tok[0].second) + "'",
             tok[0].first);
    }
    auto rate = tok[tok.size() - 2];
    auto count = tok[tok.size() - 1];
    if (tok.size() == 3) {
      double v;
      auto [pp, ec] = std::from_chars(rate.first, rate.second, v);
      if (ec != std::errc() || pp != rate.second)
        fail("E02", "header needs '<version> <name> <fps> <frames>': found 3 fields, so the frame rate or the frame count is missing",
             e);
      deviation(5, "header has no name field", rate.first);
    } else {
      header.name = std::string(tok[1].first, size_t(tok[tok.size() - 3].second - tok[1].first));
    }
    header.rate_text = std::string(text(rate));
    {
      double v = 0;
      auto [pp, ec] = std::from_chars(rate.first, rate.second, v);
      if (ec != std::errc() || pp != rate.second)
        fail("E03", "header: expected the frame rate, found '" + show(rate.first, rate.second) + "'", rate.first);
      if (!(v > 0) || !std::isfinite(v))
        fail("E03", "header: the frame rate must be a positive finite number, found '" + show(rate.first, rate.second) + "'",
             rate.first);
      try {
        header.rate = parse_rate(text(rate));
      } catch (const std::invalid_argument&) {
        fail("E03", "header: expected a decimal frame rate such as 25 or 29.97, found '" + show(rate.first, rate.second) + "'",
             rate.first);
      }
    }
    {
      int64_t n = 0;
      auto [pp, ec] = std::from_chars(count.first, count.second, n);
      if (ec != std::errc() || pp != count.second || n < 0)
        fail("E04", "header: expected the frame count (a whole number >= 0), found '" + show(count.first, count.second) + "'",
             count.first);
      header.declared = n;
    }
    if (header.version != "2.0" && header.version != "2.1")
      deviation(4, "header version '" + header.version + "' is neither 2.0 nor 2.1", tok[0].first);
  }

  // --- frames ------------------------------------------------------------------------
  // Where the token at p ends.
  static const char* token_end(const char* p, const char* e) {
    while (p < e && !is_space(*p) && *p != '#') ++p;
    return p;
  }

  void read_mask(const char* p, const char* e, Frame& f) {
    if (scan_mask_line(p, e, f.mask)) return;
    uint64_t lo = 0, hi = 0;  // flags 1..64 and 65..68
    int n = 0;
    for (;;) {
      while (p < e && is_space(*p)) ++p;
      if (p == e || *p == '#') break;
      const char c = *p;
      if ((c == '0' || c == '1') && (p + 1 == e || is_space(p[1]) || p[1] == '#')) {
        if (n < 64)
          lo |= uint64_t(c - '0') << n;
        else if (n < 68)
          hi |= uint64_t(c - '0') << (n - 64);
        else if (n == 68) {
          if (c != '0') fail("E07", "mask flag 69 must be 0 (only 68 FAPs exist), found 1", p);
          deviation(1, "mask line has 69 flags (the 69th is 0, as GRETA writes)", p);
        } else {
          fail("E07", "mask line has more than 69 flags: expected 68", p);
        }
        ++n;
        ++p;
        continue;
      }
      const char* t = token_end(p, e);
      fail("E05", "mask flag " + std::to_string(n + 1) + ": expected 0 or 1, found '" + show(p, t) + "'", p);
    }
    if (n < 68)
      fail("E06", "mask line has " + std::to_string(n) + " flags, expected 68", p);
    f.mask = std::bitset<kNumFaps>(lo) | (std::bitset<kNumFaps>(hi) << 64);
  }

  // One numeric token at p; advances p. what() names it for messages (built only for one).
  template <class What>
  double number(const char*& p, const char* e, const What& what, bool integer) {
    while (p < e && is_space(*p)) ++p;
    if (p == e || *p == '#') fail("E09", "truncated frame: expected " + what() + ", found the end of the line", p);
    const char* s = p;
    const char* q = p;
    bool neg = false;
    if (*q == '-' || *q == '+') neg = *q++ == '-';
    if (q < e && is_digit(*q)) {
      int64_t acc = 0;
      const char* d0 = q;
      while (q < e && is_digit(*q) && q - d0 < 18) acc = acc * 10 + (*q++ - '0');
      if (q == e || is_space(*q) || *q == '#') {
        double v = double(neg ? -acc : acc);
        if (v < kInt32Min || v > kInt32Max)
          fail("E11", what() + ": " + show(s, q) + " is outside the 32-bit range", s);
        p = q;
        return v;
      }
    }
    // Decimals and exponents through from_chars; anything odd (not a number, not finite,
    // out of range, a fraction where a whole number is due) gets its verdict from careful().
    const char* t = token_end(p, e);
    const char* from = (*s == '+') ? s + 1 : s;
    double v = 0;
    auto [pp, ec] = std::from_chars(from, t, v);
    if (ec != std::errc() || pp != t || !std::isfinite(v) || v < kInt32Min || v > kInt32Max ||
        (integer && v != std::floor(v)))
      v = careful(s, t, what(), integer);
    p = t;
    return v;
  }

  // The token [s, t) that from_chars did not take as it is: refused with its message, or
  // (a value below 1e-308) read as 0.
  double careful(const char* s, const char* t, const std::string& what, bool integer) {
    double v = 0;
    const char* from = (*s == '+') ? s + 1 : s;
    auto [pp, ec] = std::from_chars(from, t, v);
    std::string tokstr = show(s, t);
    bool nonfinite = false;
    {
      std::string low;
      for (const char* c = from; c < t && low.size() < 12; ++c) low += char(std::tolower(static_cast<unsigned char>(*c)));
      if (low.rfind("-", 0) == 0) low.erase(0, 1);
      nonfinite = low == "inf" || low == "infinity" || low == "nan" || low.rfind("nan(", 0) == 0;
    }
    if (nonfinite) fail("E10", what + ": non-finite value '" + tokstr + "'", s);
    if (ec == std::errc::result_out_of_range) {
      // Out of range is either overflow (refused) or underflow (a value below 1e-308: 0).
      std::string copy(from, t);
      errno = 0;
      double u = std::strtod(copy.c_str(), nullptr);
      if (std::fabs(u) > 1.0) fail("E10", what + ": '" + tokstr + "' is too large to be finite", s);
      v = 0.0;
      ec = std::errc();
      pp = t;
    }
    if (ec != std::errc() || pp != t) fail("E08", what + ": expected a number, found '" + tokstr + "'", s);
    if (v < kInt32Min || v > kInt32Max) fail("E11", what + ": " + tokstr + " is outside the 32-bit range", s);
    if (integer && v != std::floor(v)) fail("E08", what + ": expected a whole number, found '" + tokstr + "'", s);
    return v;
  }

  int integer_field(const char*& p, const char* e, const char* fap, const char* field, int lo, int hi) {
    auto what = [&] { return std::string(fap) + " " + field; };
    const char* s = p;
    while (s < e && is_space(*s)) ++s;
    double v = number(p, e, what, true);
    if (v < lo || v > hi)
      deviation(6, [&] { return what() + " is " + format_g(v) + ", outside " + std::to_string(lo) + ".." + std::to_string(hi); },
                s);
    return int(v);
  }

  // Where FAP i+1's value is on the value line starting at p (for a message's column; the
  // fast path does not keep it): after the frame number, FAP 1's 4 and FAP 2's 6 fields
  // and one token per low-level FAP the mask sets before it.
  static const char* value_token(const char* p, const char* e, const Frame& f, int i) {
    int skip = 1 + (f.mask[0] ? 4 : 0) + (f.mask[1] ? 6 : 0);
    for (int k = 2; k < i; ++k) skip += f.mask[size_t(k)];
    for (;; p = token_end(p, e)) {
      while (p < e && is_space(*p)) ++p;
      if (skip-- == 0 || p == e) return p;
    }
  }

  void read_values(const char* p, const char* e, Frame& f) {
    const char* const b0 = p;
    const char* s = p;
    while (s < e && is_space(*s)) ++s;
    double num = number(p, e, [] { return std::string("the frame number"); }, true);
    f.number = int64_t(num);
    if (frames > 0 && f.number <= last_number)
      deviation(3, [&] {
        return "frame number " + std::to_string(f.number) + " does not increase (previous " + std::to_string(last_number) + ")";
      }, s);
    last_number = f.number;
    if (f.mask[0]) {
      const char* n = "FAP 1 (viseme)";
      f.viseme.select1 = integer_field(p, e, n, "viseme_select1", 0, kNumVisemes - 1);
      f.viseme.select2 = integer_field(p, e, n, "viseme_select2", 0, kNumVisemes - 1);
      f.viseme.blend = integer_field(p, e, n, "viseme_blend", 0, 63);
      f.viseme.def = integer_field(p, e, n, "viseme_def", 0, 1);
    }
    if (f.mask[1]) {
      const char* n = "FAP 2 (expression)";
      f.expression.select1 = integer_field(p, e, n, "expression_select1", 0, kNumExpressions - 1);
      f.expression.intensity1 = integer_field(p, e, n, "expression_intensity1", 0, 63);
      f.expression.select2 = integer_field(p, e, n, "expression_select2", 0, kNumExpressions - 1);
      f.expression.intensity2 = integer_field(p, e, n, "expression_intensity2", 0, 63);
      f.expression.init_face = integer_field(p, e, n, "init_face", 0, 1);
      f.expression.def = integer_field(p, e, n, "expression_def", 0, 1);
    }
    // Low-level FAPs 3..68 in order: walk the set bits of the mask.
    const uint64_t lo = (f.mask & std::bitset<kNumFaps>(~uint64_t(0))).to_ullong() & ~uint64_t(3);
    const uint64_t hi = (f.mask >> 64).to_ullong();
    uint64_t negative[2] = {0, 0};
    if (scan_integer_values(p, e, data, data + size, lo, hi, f, negative)) {
      p = e;
    } else {
      for (int word = 0; word < 2; ++word)
        for (uint64_t bits = word ? hi : lo; bits; bits &= bits - 1) {
          const int i = std::countr_zero(bits) + 64 * word;
          const double v =
              number(p, e, [i] { return "FAP " + std::to_string(i + 1) + " (" + fap_table()[size_t(i)].name + ")"; }, false);
          f.v[size_t(i)] = v;
          negative[word] |= uint64_t(v < 0) << (i - 64 * word);
        }
    }
    while (p < e && is_space(*p)) ++p;
    if (p < e && *p != '#') {
      const char* t = token_end(p, e);
      // A second mask line where the values should be: say so.
      int flags = 0;
      bool mask_like = true;
      for (const char* q = b0; q < e && mask_like;) {
        while (q < e && is_space(*q)) ++q;
        if (q == e || *q == '#') break;
        const char* te = token_end(q, e);
        mask_like = te - q == 1 && (*q == '0' || *q == '1');
        ++flags;
        q = te;
      }
      std::string hint = mask_like && flags >= 68 ? " (this line looks like a mask line: is a value line missing?)" : "";
      fail("E14", "frame has more values than its mask line sets (" + std::to_string(f.mask.count()) +
                      " FAPs): unexpected '" + show(p, t) + "'" + hint, p);
    }
    const uint64_t below_lo = negative[0] & unidirectional_lo_, below_hi = negative[1] & unidirectional_hi_;
    if (below_lo | below_hi) unidirectional_below_zero(b0, e, f, below_lo, below_hi);
  }

  // W07 for each unidirectional FAP below 0 (bit i of lo/hi: FAP i+1 / i+65), in FAP
  // order; once no more of them are shown they are only counted.
  void unidirectional_below_zero(const char* line, const char* e, const Frame& f, uint64_t lo, uint64_t hi) {
    if (!opt.strict && warn_count[7] >= kMaxWarningsPerCode) {
      count_unshown(7, std::popcount(lo) + std::popcount(hi));
      return;
    }
    for (int word = 0; word < 2; ++word)
      for (uint64_t bits = word ? hi : lo; bits; bits &= bits - 1) {
        const int i = std::countr_zero(bits) + 64 * word;
        if (counted(7))
          report(7, "FAP " + std::to_string(i + 1) + " (" + fap_table()[size_t(i)].name + ") is unidirectional but " +
                        format_g(f.v[size_t(i)]), value_token(line, e, f, i), -1);
      }
  }

  // Bit i set: FAP i+1 is unidirectional (values below 0 are a deviation).
  static inline const uint64_t unidirectional_lo_ = [] {
    uint64_t m = 0;
    for (int i = 2; i < 64; ++i) m |= uint64_t(!fap_table()[size_t(i)].bidirectional) << i;
    return m;
  }();
  static inline const uint64_t unidirectional_hi_ = [] {
    uint64_t m = 0;
    for (int i = 64; i < kNumFaps; ++i) m |= uint64_t(!fap_table()[size_t(i)].bidirectional) << (i - 64);
    return m;
  }();

  bool next(Frame& f) {
    if (done) return false;
    const char *b, *e;
    if (!content_line(b, e)) {
      finish();
      return false;
    }
    f.mask.reset();
    f.v.fill(0.0);
    f.viseme = {};
    f.expression = {};
    read_mask(b, e, f);
    int64_t mask_line = line_no;
    if (!content_line(b, e))
      fail("E09", "truncated frame: the mask line " + std::to_string(mask_line) + " has no value line", nullptr, mask_line);
    read_values(b, e, f);
    ++frames;
    return true;
  }

  void finish() {
    done = true;
    if (frames != header.declared)
      deviation(2, [&] { return "header declares " + std::to_string(header.declared) + " frames, the file has " + std::to_string(frames); },
                nullptr, 1);
  }
};

Reader::Reader(std::unique_ptr<Impl> i) : impl_(std::move(i)) {}
Reader::Reader(Reader&&) noexcept = default;
Reader& Reader::operator=(Reader&&) noexcept = default;
Reader::~Reader() = default;

Reader Reader::open(const std::string& path, ReadOptions options) {
  auto im = std::make_unique<Impl>();
  im->opt = std::move(options);
  if (path == "-") {
    im->fd = 0;
    im->file = "<stdin>";
  } else {
    im->file = path;
    im->fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (im->fd < 0) im->fail("E00", std::string("cannot open: ") + std::strerror(errno), nullptr, 0);
    im->own_fd = true;
    struct stat st;
    if (fstat(im->fd, &st) == 0 && S_ISDIR(st.st_mode)) im->fail("E00", "is a directory, expected a .fap file", nullptr, 0);
  }
  im->storage.resize(kChunk);
  im->data = im->storage.data();
  im->read_header();
  return Reader(std::move(im));
}

Reader Reader::from_memory(std::string_view text, std::string display_name, ReadOptions options) {
  auto im = std::make_unique<Impl>();
  im->opt = std::move(options);
  im->file = std::move(display_name);
  im->data = text.data();
  im->size = text.size();
  im->eof = true;
  im->read_header();
  return Reader(std::move(im));
}

const Header& Reader::header() const { return impl_->header; }
bool Reader::next(Frame& f) { return impl_->next(f); }
int64_t Reader::frames_read() const { return impl_->frames; }
int64_t Reader::warnings() const { return impl_->warnings; }
const std::string& Reader::file() const { return impl_->file; }

namespace {
Stream drain(Reader r) {
  Stream s;
  s.header = r.header();
  Frame f;
  while (r.next(f)) s.frames.push_back(f);
  return s;
}
}  // namespace

Stream read_stream(const std::string& path, ReadOptions options) { return drain(Reader::open(path, std::move(options))); }
Stream read_stream_from_memory(std::string_view text, std::string display_name, ReadOptions options) {
  return drain(Reader::from_memory(text, std::move(display_name), std::move(options)));
}

}  // namespace fap
