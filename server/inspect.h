// Untrusted .vdb files are read in a child process, never in the server: OpenVDB's reader can
// crash or balloon on a corrupt file (issue 14: a mutated torus aborts it in bloscFromStream;
// a 300-byte file makes it allocate gigabytes). haze-inspect (inspect_main.cpp) reads the
// file as a render would and prints what the API says about it; inspectVolume runs it under
// CPU-time, address-space and wall-clock limits, so a crash or a limit costs the child only
// and comes back as a clean Error.
#pragma once

#include <cstdint>
#include <filesystem>

#include <nlohmann/json.hpp>

namespace haze {

// Defaults: a small hostile upload is answered within 10 s. Big files get more, in proportion
// (forFile): reading a 331 MB file of 82 M voxels took 8.2 s of CPU and 1.4 GB here.
struct InspectLimits {
  int cpuSeconds = 8;
  int wallSeconds = 9;
  std::uint64_t addressSpaceBytes = 2ull << 30;
  // These limits plus 1 s of CPU (and of wall clock) per 16 MiB of the file and 8 bytes of
  // address space per byte of it.
  InspectLimits forFile(std::uint64_t fileBytes) const;
};

// The description of `file` (describeVolume's JSON), read by `inspector` (the haze-inspect
// program) in a child process. Throws Error: the loader's own refusal (code and message), or
// InvalidVolume when the child crashed, ran out of memory or time.
nlohmann::json inspectVolume(const std::filesystem::path& inspector, const std::filesystem::path& file,
                             const InspectLimits& limits);

// haze-inspect next to the running program (haze-server and haze-inspect install together).
std::filesystem::path defaultInspector();

}  // namespace haze
