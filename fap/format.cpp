// Number formatting and diagnostics shared by the reader, the writer and the tools.
#include <charconv>
#include <cmath>
#include <cstdio>

#include "fap/fap.h"

namespace fap {

std::string format_g(double v) {
  char b[32];
  int n = std::snprintf(b, sizeof b, "%g", v);
  return std::string(b, size_t(n));
}

std::string format_exact(double v) {
  char b[32];
  auto [end, ec] = std::to_chars(b, b + sizeof b, v);  // shortest form that reads back exactly
  return std::string(b, end);
}

std::string Diagnostic::str(bool error) const {
  char pos[48] = "";
  if (line > 0 && column > 0)
    std::snprintf(pos, sizeof pos, ":%lld:%lld", static_cast<long long>(line), static_cast<long long>(column));
  else if (line > 0)
    std::snprintf(pos, sizeof pos, ":%lld", static_cast<long long>(line));
  std::string s;
  s.append(file).append(pos).append(error ? ": error: " : ": warning: ").append(message);
  if (!code.empty()) s.append(" [").append(code).append("]");
  return s;
}

ParseError::ParseError(Diagnostic d) : std::runtime_error(d.str(true)), d_(std::move(d)) {}

Policy parse_policy(std::string_view n) {
  if (n == "hold") return Policy::Hold;
  if (n == "zero") return Policy::Zero;
  if (n == "interpolate") return Policy::Interpolate;
  throw std::invalid_argument("unknown policy '" + std::string(n) + "' (expected hold, zero or interpolate)");
}

const char* policy_name(Policy p) {
  switch (p) {
    case Policy::Hold: return "hold";
    case Policy::Zero: return "zero";
    case Policy::Interpolate: return "interpolate";
  }
  return "?";
}

Dialect parse_dialect(std::string_view n) {
  if (n == "canonical") return Dialect::Canonical;
  if (n == "xface") return Dialect::Xface;
  if (n == "greta") return Dialect::Greta;
  throw std::invalid_argument("unknown dialect '" + std::string(n) + "' (expected canonical, xface or greta)");
}

const char* dialect_name(Dialect d) {
  switch (d) {
    case Dialect::Canonical: return "canonical";
    case Dialect::Xface: return "xface";
    case Dialect::Greta: return "greta";
  }
  return "?";
}

}  // namespace fap
