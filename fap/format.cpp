// Number formatting and diagnostics shared by the reader, the writer and the tools.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <span>
#include <stdexcept>
#include <string>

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

namespace {

constexpr PolicyInfo kPolicies[] = {
    {Policy::Hold, "hold", "last value"},
    {Policy::Zero, "zero", "as Xface/GRETA"},
    {Policy::Interpolate, "interpolate", "from the symmetric FAP"},
};
constexpr DialectInfo kDialects[] = {
    {Dialect::Canonical, "canonical", "2.1"},
    {Dialect::Xface, "xface", "the header name as one token"},
    {Dialect::Greta, "greta", "integers, 69 flags, no FAP 1/2"},
};

// "a, b or c": the table's names for an error message.
template <typename Info>
std::string expected_names(std::span<const Info> table) {
  std::string s;
  for (size_t i = 0; i < table.size(); ++i)
    s.append(i == 0 ? "" : i + 1 == table.size() ? " or " : ", ").append(table[i].name);
  return s;
}

}  // namespace

std::span<const PolicyInfo> policy_table() { return kPolicies; }
std::span<const DialectInfo> dialect_table() { return kDialects; }

Policy parse_policy(std::string_view n) {
  for (const PolicyInfo& p : kPolicies)
    if (n == p.name) return p.policy;
  throw std::invalid_argument("unknown policy '" + std::string(n) + "' (expected " + expected_names(policy_table()) +
                              ")");
}

const char* policy_name(Policy p) {
  for (const PolicyInfo& i : kPolicies)
    if (i.policy == p) return i.name;
  return "?";
}

Dialect parse_dialect(std::string_view n) {
  for (const DialectInfo& d : kDialects)
    if (n == d.name) return d.dialect;
  throw std::invalid_argument("unknown dialect '" + std::string(n) + "' (expected " + expected_names(dialect_table()) +
                              ")");
}

const char* dialect_name(Dialect d) {
  for (const DialectInfo& i : kDialects)
    if (i.dialect == d) return i.name;
  return "?";
}

}  // namespace fap
