// libFuzzer target: any bytes given to the scene parser yield a Scene or a haze::Error naming
// a field, never another exception, a crash or undefined behaviour (built with ASan/UBSan).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "error.h"
#include "scene.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    haze::parseSceneText(std::string(reinterpret_cast<const char*>(data), size));
  } catch (const haze::Error&) {
  }
  return 0;  // anything else escapes and libFuzzer reports it
}
