// SHA-256 of a byte string as 64 lower-case hex digits: the volume ids of the store and client.
#pragma once

#include <string>
#include <string_view>

namespace haze {

std::string sha256Hex(std::string_view bytes);

}  // namespace haze
