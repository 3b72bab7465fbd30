// The reader's fast paths for the common shapes of .fap lines (internal to fap/). Each
// takes a line [p, e) and returns false, having kept nothing, for any other shape: the
// reader's general path then reads that line and words its messages.
#pragma once

#include <bitset>
#include <cstdint>

#include "fap/fap.h"

namespace fap {

// A mask line of exactly 68 single-digit flags separated by single blanks (then blanks
// or a comment).
bool scan_mask_line(const char* p, const char* e, std::bitset<kNumFaps>& mask);

// The low-level values of a value line whose remaining tokens are integers of an optional
// '-' and 1 to 8 digits, one per set bit of lo (FAPs 1..64) and hi (65..68), into f.v.
// Bit i of negative[0]/[1] is set where that FAP's value is below 0. [begin, end) is the
// buffer around the line: bytes from 8 before p to 64 past e are loaded.
bool scan_integer_values(const char* p, const char* e, const char* begin, const char* end, uint64_t lo, uint64_t hi,
                         Frame& f, uint64_t negative[2]);

}  // namespace fap
