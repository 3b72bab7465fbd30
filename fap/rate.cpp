// Exact frame rates: decimals as written, NTSC rates as n*1000/1001.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "fap/fap.h"

namespace fap {
namespace {

Rational reduced(int64_t num, int64_t den) {
  int64_t g = std::gcd(num, den);
  return {num / g, den / g};
}

[[noreturn]] void bad(std::string_view text) {
  throw std::invalid_argument("expected a positive frame rate, found '" + std::string(text) + "'");
}

}  // namespace

Rational parse_rate(std::string_view t) {
  if (t.empty()) bad(t);
  // "num/den" (what `feri convert --fps 30000/1001` takes)
  if (auto slash = t.find('/'); slash != std::string_view::npos) {
    int64_t n = 0, d = 0;
    auto a = std::from_chars(t.data(), t.data() + slash, n);
    auto b = std::from_chars(t.data() + slash + 1, t.data() + t.size(), d);
    if (a.ec != std::errc() || a.ptr != t.data() + slash || b.ec != std::errc() || b.ptr != t.data() + t.size() ||
        n <= 0 || d <= 0)
      bad(t);
    return reduced(n, d);
  }
  size_t i = 0;
  if (t[0] == '+') i = 1;
  int64_t whole = 0, frac = 0, scale = 1;
  int digits = 0, decimals = 0;
  // At most 9 digits on each side of the point, so whole * scale + frac fits in 64 bits.
  for (; i < t.size() && t[i] >= '0' && t[i] <= '9'; ++i, ++digits) {
    if (digits >= 9) bad(t);
    whole = whole * 10 + (t[i] - '0');
  }
  if (i < t.size() && t[i] == '.') {
    for (++i; i < t.size() && t[i] >= '0' && t[i] <= '9'; ++i, ++decimals) {
      if (decimals >= 9) bad(t);
      frac = frac * 10 + (t[i] - '0');
      scale *= 10;
    }
  }
  if (i != t.size() || digits + decimals == 0) bad(t);
  int64_t num = whole * scale + frac;
  if (num <= 0) bad(t);
  if (decimals > 0 && decimals <= 3) {
    double v = double(num) / double(scale);
    for (int n : {24, 30, 48, 60, 120})
      if (std::fabs(v - n * 1000.0 / 1001.0) < 0.0006) return {n * 1000, 1001};
  }
  return reduced(num, scale);
}

std::string format_rate(Rational r) {
  if (r.den == 1) return std::to_string(r.num);
  if (r.den == 1001 && r.num % 1000 == 0) {  // NTSC: the usual 2 or 3 decimals (29.97, 23.976)
    char b[32];
    std::snprintf(b, sizeof b, "%.3f", r.value());
    std::string s = b;
    while (s.back() == '0') s.pop_back();
    return s;
  }
  // A denominator of 2^a 5^b has an exact decimal: printed from the integers, not a double.
  int64_t d = r.den, k = 0, pow10 = 1;
  while (d % 10 == 0) d /= 10, ++k;
  while (d % 2 == 0) d /= 2, ++k;
  while (d % 5 == 0) d /= 5, ++k;
  if (d == 1 && k <= 18) {
    for (int i = 0; i < k; ++i) pow10 *= 10;
    __int128 scaled = __int128(r.num) * (pow10 / r.den);
    std::string whole = std::to_string(int64_t(scaled / pow10));
    std::string frac = std::to_string(int64_t(scaled % pow10));
    frac.insert(0, size_t(k) - frac.size(), '0');
    while (!frac.empty() && frac.back() == '0') frac.pop_back();
    // Four decimals at least where fewer read back as an NTSC rate: 2997/100 ("29.9700" in
    // a file) written "29.97" would be read as 30000/1001.
    std::string dec = frac.empty() ? whole : whole + "." + frac;
    if (parse_rate(dec) == r) return dec;
    frac.append(4 - std::min<size_t>(4, frac.size()), '0');
    return whole + "." + frac;
  }
  return std::to_string(r.num) + "/" + std::to_string(r.den);  // no exact decimal: parse_rate reads this form
}

}  // namespace fap
