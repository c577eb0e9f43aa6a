// Volume ids: the SHA-256 of a .vdb file's bytes, 64 lower-case hex digits (common/sha256.h).
#pragma once

#include <string_view>

namespace haze {

inline bool isVolumeId(std::string_view id) {
  return id.size() == 64 && id.find_first_not_of("0123456789abcdef") == std::string_view::npos;
}

}  // namespace haze
