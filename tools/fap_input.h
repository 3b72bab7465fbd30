// Shared by the FAP-file commands: opening a .fap or FBA file (told apart by its first
// byte) or standard input, writing either format (chosen by the output's extension), and
// the choices of --policy and --dialect, read from fap's tables.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "fap/fap.h"

namespace feri::tools {

inline fap::Source open_fap(const std::string& path, bool strict = false) {
  fap::ReadOptions o;
  o.strict = strict;
  return fap::Source::open(path, o);
}

// FBA when path ends in ".fba", else the .fap dialect.
inline fap::Sink fap_writer(const std::string& path, std::FILE* out, fap::Dialect dialect = fap::Dialect::Canonical,
                            fap::FbaOptions fba = {}) {
  return fap::Sink(out, fap::is_fba_path(path), dialect, fba);
}

// The names of fap::policy_table() or fap::dialect_table(), for CLI::IsMember.
template <typename Info>
std::vector<std::string> choice_names(std::span<const Info> table) {
  std::vector<std::string> names;
  for (const Info& i : table) names.emplace_back(i.name);
  return names;
}

// "hold (last value), zero (as Xface/GRETA), ...": the choices for an option's help.
template <typename Info>
std::string choice_help(std::span<const Info> table) {
  std::string s;
  for (const Info& i : table) s.append(s.empty() ? "" : ", ").append(i.name).append(" (").append(i.summary).append(")");
  return s;
}

}  // namespace feri::tools
