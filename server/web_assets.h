// The web page's files (server/web/), embedded at build time by cmake/EmbedFiles.cmake.
#pragma once

#include <optional>
#include <string_view>

namespace haze {

// The bytes of the embedded file `name` (a file name, no folder), or nothing.
std::optional<std::string_view> embeddedFile(std::string_view name);

}  // namespace haze
