// A check of the numbers in outside JSON before it is read. nlohmann converts a stored
// number to the type asked for with a plain cast, which is undefined behaviour for a float
// beyond the type's range: 1.6e17 read as an int (a fuzzed wrinkle model header), 1e300 as
// a float. The readers of files a user hands us (the face model, the wrinkle model's
// header) call this first and refuse the file. Integers need no check: C++20 converts them
// between integer types modulo 2^n, and each reader's own range checks refuse the result.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>

namespace feri::render {

// The magnitude past which a float in our files is refused: none of our fields needs more,
// and every float up to it converts to int and to float.
inline constexpr double kMaxJsonFloat = 2147483647.0;

// The first float in `j` (depth first) that is not finite or exceeds kMaxJsonFloat in
// magnitude; nullopt when there is none. Iterative: a fuzzed file nests arrays deeply.
std::optional<double> json_float_out_of_range(const nlohmann::json& j);

// The readers' message for such a number x: "number out of range (1.6e+17)".
std::string number_out_of_range(double x);

}  // namespace feri::render
