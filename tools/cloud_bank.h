// A procedural cloud bank: clusters of noisy puffs over a wide, flat layer, mostly empty
// space, as production cloudscapes are. For the large-volume test and benchmark (issue 12).
#pragma once

#include <cstdint>
#include <filesystem>

#include <glm/glm.hpp>

namespace haze {

struct CloudBankSpec {
  glm::ivec3 size{3300, 300, 3300};  // the layer's extent, in voxels
  int clouds = 1350;                 // clusters of puffs
  std::uint32_t seed = 1;
};

struct CloudBankStats {
  std::uint64_t activeVoxels = 0;
  glm::ivec3 boxMin{0}, boxMax{0};  // the active index box, inclusive
};

// Writes the bank as a fog volume (grid "density", values in (0, 1], voxel size 1) to `file`.
CloudBankStats writeCloudBank(const std::filesystem::path& file, const CloudBankSpec& spec);

}  // namespace haze
