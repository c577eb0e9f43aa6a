// libFuzzer target: any bytes uploaded as a volume are read by haze-inspect in a child process
// (server/inspect.h); the server's side gets a description or a haze::Error, never a crash or
// a hang, whatever the child does. The child runs the real OpenVDB reader, so its crashes
// and limits are what is exercised; coverage guidance sees only this side.
//   HAZE_INSPECT=build/bin/haze-inspect fuzz_inspect CORPUS_DIR
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>

#include "error.h"
#include "inspect.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path inspector = [] {
    const char* path = std::getenv("HAZE_INSPECT");
    return std::filesystem::path(path ? path : "haze-inspect");
  }();
  static const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("haze-fuzz-" + std::to_string(::getpid()) + ".vdb");
  std::ofstream(file, std::ios::binary).write(reinterpret_cast<const char*>(data), std::streamsize(size));
  haze::InspectLimits limits;
  limits.cpuSeconds = 2;
  limits.wallSeconds = 3;
  limits.addressSpaceBytes = 1ull << 30;
  try {
    nlohmann::json description = haze::inspectVolume(inspector, file, limits);
    if (!description.is_object() || !description.contains("grids")) std::abort();  // a reply without its fields
  } catch (const haze::Error& e) {
    if (e.code() == haze::ErrorCode::Internal) std::abort();  // the child could not even run
  }
  return 0;
}
