// haze-server's configuration: each flag (--port) also from an environment variable (HAZE_PORT).
#pragma once

#include <cstdint>
#include <string>

#include "command_line.h"
#include "inspect.h"
#include "level_of_detail.h"

namespace haze {

struct ServerConfig {
  std::string host = "127.0.0.1";
  int port = 8080;
  std::string dataDir = "haze-data";
  std::string token;                               // empty: no authentication
  std::uint64_t maxUploadBytes = 2048ull << 20;    // POST /v1/volumes
  std::uint64_t maxJsonBytes = 1ull << 20;         // render requests
  std::size_t queueCapacity = 16;                  // renders waiting; beyond it 503
  std::uint64_t gpuVolumeBytes = kDefaultGpuVolumeBytes;  // resident volumes (LRU); a level must fit
  std::uint64_t afmCacheBytes = 1024ull << 20;     // cached light maps (LRU)
  int timeoutSeconds = 15;                         // socket read and write timeouts
  int connections = 128;                           // connection threads (idle clients hold one each)
  InspectLimits inspectLimits;                     // haze-inspect, the child that reads uploads
};

// haze-server's options, each setting a field of `config`: flags over environment variables
// over the defaults above once parsed.
CommandLine serverCommandLine(ServerConfig& config);

}  // namespace haze
