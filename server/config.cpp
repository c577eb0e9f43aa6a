// Flags and HAZE_* environment variables; see config.h.
#include "config.h"

#include <cstdlib>
#include <functional>
#include <stdexcept>
#include <vector>

namespace haze {
namespace {

struct Option {
  const char* flag;
  const char* env;
  const char* help;
  std::function<void(const std::string&)> set;
};

std::uint64_t positive(const std::string& name, const std::string& value, std::uint64_t scale = 1) {
  std::size_t used = 0;
  long long n = -1;
  try {
    n = std::stoll(value, &used);
  } catch (const std::exception&) {
  }
  if (n <= 0 || used != value.size()) throw std::invalid_argument(name + ": must be a positive integer, not '" + value + "'");
  return std::uint64_t(n) * scale;
}

}  // namespace

bool parseServerConfig(int argc, char** argv, ServerConfig& c, std::string& usage) {
  const std::vector<Option> options = {
      {"--host", "HAZE_HOST", "address to listen on (default 127.0.0.1)", [&](const std::string& v) { c.host = v; }},
      {"--port", "HAZE_PORT", "port (default 8080; 0: any free port, printed at start)",
       [&](const std::string& v) {
         std::uint64_t p = v == "0" ? 0 : positive("--port", v);
         if (p > 65535) throw std::invalid_argument("--port: must be at most 65535");
         c.port = int(p);
       }},
      {"--data-dir", "HAZE_DATA_DIR", "volume store folder (default ./haze-data)", [&](const std::string& v) { c.dataDir = v; }},
      {"--token", "HAZE_TOKEN", "bearer token every route but /healthz requires (default: none)",
       [&](const std::string& v) { c.token = v; }},
      {"--max-upload-mb", "HAZE_MAX_UPLOAD_MB", "largest volume upload (default 2048)",
       [&](const std::string& v) { c.maxUploadBytes = positive("--max-upload-mb", v, 1ull << 20); }},
      {"--max-json-kb", "HAZE_MAX_JSON_KB", "largest render request (default 1024)",
       [&](const std::string& v) { c.maxJsonBytes = positive("--max-json-kb", v, 1ull << 10); }},
      {"--queue", "HAZE_QUEUE", "renders that may wait; more get 503 (default 16)",
       [&](const std::string& v) { c.queueCapacity = positive("--queue", v); }},
      {"--gpu-volume-mb", "HAZE_GPU_VOLUME_MB", "GPU memory for resident volumes (default 2048)",
       [&](const std::string& v) { c.gpuVolumeBytes = positive("--gpu-volume-mb", v, 1ull << 20); }},
      {"--afm-cache-mb", "HAZE_AFM_CACHE_MB", "GPU memory for cached light maps (default 1024)",
       [&](const std::string& v) { c.afmCacheBytes = positive("--afm-cache-mb", v, 1ull << 20); }},
      {"--timeout-s", "HAZE_TIMEOUT_S", "socket read and write timeout: a client silent this long is dropped (default 15)",
       [&](const std::string& v) { c.timeoutSeconds = int(positive("--timeout-s", v)); }},
      {"--connections", "HAZE_CONNECTIONS", "connections served at once; idle ones hold a slot (default 128)",
       [&](const std::string& v) { c.connections = int(positive("--connections", v)); }},
      {"--inspect-memory-mb", "HAZE_INSPECT_MEMORY_MB", "address space of the child that reads an upload (default 2048)",
       [&](const std::string& v) { c.inspectLimits.addressSpaceBytes = positive("--inspect-memory-mb", v, 1ull << 20); }},
      {"--inspect-cpu-s", "HAZE_INSPECT_CPU_S", "CPU seconds that child may use (default 8; wall clock: one more)",
       [&](const std::string& v) {
         c.inspectLimits.cpuSeconds = int(positive("--inspect-cpu-s", v));
         c.inspectLimits.wallSeconds = c.inspectLimits.cpuSeconds + 1;
       }},
  };
  usage = "usage: haze-server [options]\n";
  for (const Option& o : options) usage += std::string("  ") + o.flag + " VALUE (" + o.env + "): " + o.help + "\n";
  for (const Option& o : options)
    if (const char* value = std::getenv(o.env)) o.set(value);
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "-h" || arg == "--help") return false;
    const Option* match = nullptr;
    for (const Option& o : options)
      if (arg == o.flag) match = &o;
    if (!match) throw std::invalid_argument("unknown option '" + arg + "'");
    if (i + 1 >= argc) throw std::invalid_argument(arg + ": needs a value");
    match->set(argv[++i]);
  }
  return true;
}

}  // namespace haze
