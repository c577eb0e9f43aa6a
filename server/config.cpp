// Flags and HAZE_* environment variables; see config.h.
#include "config.h"

namespace haze {

CommandLine serverCommandLine(ServerConfig& c) {
  CommandLine options("haze-server");
  options.value("--host", "ADDRESS", "address to listen on (default 127.0.0.1)", text(c.host), "HAZE_HOST");
  options.value("--port", "PORT", "port (default 8080; 0: any free port, printed at start)",
                [&c](const std::string& v) { c.port = int(integer(v, 0, 65535)); }, "HAZE_PORT");
  options.value("--data-dir", "DIR", "volume store folder (default ./haze-data)", text(c.dataDir), "HAZE_DATA_DIR");
  options.value("--token", "TOKEN", "bearer token every route but /healthz requires\n(default: none)", text(c.token),
                "HAZE_TOKEN");
  options.value("--max-upload-mb", "MB", "largest volume upload (default 2048)", positive(c.maxUploadBytes, 1ull << 20),
                "HAZE_MAX_UPLOAD_MB");
  options.value("--max-json-kb", "KB", "largest render request (default 1024)", positive(c.maxJsonBytes, 1ull << 10),
                "HAZE_MAX_JSON_KB");
  options.value("--queue", "N", "renders that may wait; more get 503 (default 16)", positive(c.queueCapacity),
                "HAZE_QUEUE");
  options.value("--gpu-volume-mb", "MB", "GPU memory for resident volumes (default 2048); a volume over\nit renders at a coarser level of detail",
                positive(c.gpuVolumeBytes, 1ull << 20), "HAZE_GPU_VOLUME_MB");
  options.value("--afm-cache-mb", "MB", "GPU memory for cached light maps (default 1024)",
                positive(c.afmCacheBytes, 1ull << 20), "HAZE_AFM_CACHE_MB");
  options.value("--timeout-s", "S", "socket read and write timeout: a client silent this long\nis dropped (default 15)",
                positive(c.timeoutSeconds), "HAZE_TIMEOUT_S");
  options.value("--connections", "N", "connections served at once; idle ones hold a slot\n(default 128)",
                positive(c.connections), "HAZE_CONNECTIONS");
  options.value("--inspect-memory-mb", "MB", "address space of the child that reads an upload\n(default 2048)",
                positive(c.inspectLimits.addressSpaceBytes, 1ull << 20), "HAZE_INSPECT_MEMORY_MB");
  options.value("--inspect-cpu-s", "S", "CPU seconds that child may use\n(default 8; wall clock: one more)",
                [&c](const std::string& v) {
                  c.inspectLimits.cpuSeconds = int(positiveInteger(v, INT_MAX - 1));
                  c.inspectLimits.wallSeconds = c.inspectLimits.cpuSeconds + 1;
                },
                "HAZE_INSPECT_CPU_S");
  return options;
}

}  // namespace haze
