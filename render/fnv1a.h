// FNV-1a 64, the project's one hash: the wrinkle model file's checksum
// (feri::model_checksum) and the photo hashes in face models (hash_file, from a start of its
// own). Not cryptographic: it notices a corrupted file or a changed photo.
#pragma once

#include <cstdint>
#include <string_view>

namespace feri::render {

inline constexpr uint64_t kFnv1a64Basis = 0xcbf29ce484222325ull;

// The hash of `bytes` continued from `h` (the basis for a fresh hash), so that a file can
// be hashed a chunk at a time.
inline uint64_t fnv1a64(std::string_view bytes, uint64_t h = kFnv1a64Basis) {
  for (char c : bytes) h = (h ^ uint8_t(c)) * 0x100000001b3ull;
  return h;
}

}  // namespace feri::render
