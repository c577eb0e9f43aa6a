// The durable volume store: content-addressed .vdb files under <data dir>/volumes, written
// atomically (temporary file, fsync, validation in a child process, rename). The folder is the truth: several
// servers may share it (replicas behind a load balancer); each keeps only a cache of the
// descriptions and checks the folder on every look-up.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "inspect.h"

namespace haze {

struct StoredVolume {
  std::string id;                // sha256 of the bytes, 64 lower-case hex digits
  std::uint64_t bytes = 0;
  nlohmann::json description;    // grids, world bounds, voxel counts, warnings
};

// Feeds an upload's bytes to `sink` chunk by chunk (httplib's ContentReader has this shape);
// false when the transfer failed or `sink` refused a chunk.
using ChunkSink = std::function<bool(const char* data, std::size_t length)>;
using ChunkSource = std::function<bool(const ChunkSink& sink)>;

class VolumeStore {
 public:
  // Indexes what is there; files whose content does not match their name, or that no longer
  // load, are moved to <data dir>/corrupt and logged. Temporary files of uploads whose writer
  // is gone (no lock held on them) are removed.
  VolumeStore(std::filesystem::path dataDir, std::filesystem::path inspector = defaultInspector(),
              InspectLimits limits = {});

  // Stores the bytes `source` yields, at most `maxBytes` of them, streamed to disk and hashed
  // on the way; returns the volume and whether it was new. Throws Error: VolumeTooLarge past
  // maxBytes, InvalidVolume (or the loader's code) naming the reason when the bytes are not a
  // renderable volume; nothing is left behind.
  std::pair<StoredVolume, bool> put(const ChunkSource& source, std::uint64_t maxBytes);
  std::pair<StoredVolume, bool> put(const std::string& bytes);
  std::optional<StoredVolume> find(const std::string& id) const;
  std::vector<StoredVolume> list() const;
  bool remove(const std::string& id);
  std::filesystem::path path(const std::string& id) const;

 private:
  std::filesystem::path dir_;
  std::filesystem::path inspector_;
  InspectLimits limits_;
  mutable std::mutex mutex_;
  mutable std::map<std::string, StoredVolume> volumes_;  // descriptions seen so far
};

}  // namespace haze
