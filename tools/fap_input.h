// Shared by the FAP-file commands: opening a .fap or FBA file (told apart by its first
// byte) or standard input, and writing either format (chosen by the output's extension).
#pragma once

#include <string>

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

}  // namespace feri::tools
