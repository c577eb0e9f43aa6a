// The durable volume store: content-addressed .vdb files under <data dir>/volumes, written
// atomically (temporary file, fsync, validation, rename). The folder is the truth: several
// servers may share it (replicas behind a load balancer); each keeps only a cache of the
// descriptions and checks the folder on every look-up.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace haze {

struct StoredVolume {
  std::string id;                // sha256 of the bytes, 64 lower-case hex digits
  std::uint64_t bytes = 0;
  nlohmann::json description;    // grids, world bounds, voxel counts, warnings
};

class VolumeStore {
 public:
  // Indexes what is there; files whose content does not match their name, or that no longer
  // load, are moved to <data dir>/corrupt and logged.
  explicit VolumeStore(std::filesystem::path dataDir);

  // Stores `body`; returns the volume and whether it was new. Throws Error(InvalidVolume)
  // naming the reason when the bytes are not a renderable volume; nothing is left behind.
  std::pair<StoredVolume, bool> put(const std::string& body);
  std::optional<StoredVolume> find(const std::string& id) const;
  std::vector<StoredVolume> list() const;
  bool remove(const std::string& id);
  std::filesystem::path path(const std::string& id) const;

  static bool isValidId(const std::string& id);

  // Temporary files older than this are left over from a crash and removed on start.
  static constexpr std::chrono::hours kStaleTemporary{1};

 private:
  std::filesystem::path dir_;
  mutable std::mutex mutex_;
  mutable std::map<std::string, StoredVolume> volumes_;  // descriptions seen so far
};

// What the API says about a volume file: its grids, the chosen grid's world bounds and voxels.
nlohmann::json describeVolume(const std::filesystem::path& file);

}  // namespace haze
