// Shared by the FAP-file commands: opening a file or stdin with lenient/strict options.
#pragma once

#include <string>

#include "fap/fap.h"

namespace feri::tools {

inline fap::Reader open_fap(const std::string& path, bool strict = false) {
  fap::ReadOptions o;
  o.strict = strict;
  return fap::Reader::open(path, o);
}

}  // namespace feri::tools
