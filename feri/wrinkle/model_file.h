// The wrinkle model's file (spec/feri-model.md): a versioned binary of a JSON header,
// little-endian arrays and an FNV-1a checksum.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "feri/wrinkle/wrinkle_model.h"

namespace feri {

std::string serialise_model(const WrinkleModel& m);
// The checksum a model file ends with (FNV-1a 64), of every byte before it.
uint64_t model_checksum(std::string_view bytes);
// `name` names the file in errors. Throws ModelError for a wrong magic, an unknown version,
// a truncated or corrupted file (checksum), or inconsistent sizes.
WrinkleModel parse_model(std::string_view bytes, const std::string& name);
WrinkleModel load_model(const std::filesystem::path& path);

}  // namespace feri
