// Loads one scalar grid of an OpenVDB file into a dense, padded voxel block on the CPU.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

namespace haze {

// Largest dense block accepted by default (float voxels, padding included).
inline constexpr std::uint64_t kDefaultMaxVolumeBytes = 1ull << 30;  // 1 GiB

struct GridInfo {
  std::string name;
  std::string type;   // OpenVDB value type, e.g. "float"
  std::string gridClass;
  std::uint64_t activeVoxels = 0;
};

// Voxel n of `density` (x fastest) holds the value at index coordinate indexMin + n.
// The block covers the active bounding box plus one voxel of background on every side,
// the support of trilinear interpolation, so sampling outside it gives exactly 0.
struct Volume {
  std::string file;
  std::string gridName;
  std::vector<GridInfo> grids;           // every grid in the file
  glm::ivec3 indexMin{0};
  glm::ivec3 dims{0};                    // 0 when the grid is empty
  glm::dmat4 worldFromIndex{1.0};        // the grid's affine transform
  std::vector<float> density;            // negative values stored as 0
  float maxDensity = 0;
  std::string emissionGrid;              // empty: no emission grid was asked for
  std::vector<float> emission;           // the emission grid on the same block (empty without one)
  float maxEmission = 0;
  std::uint64_t activeVoxels = 0;        // leaf voxels plus voxels covered by active tiles
  std::vector<std::string> warnings;

  bool empty() const { return maxDensity <= 0 && maxEmission <= 0; }
  // The world-space corners of the padded block's voxel-centre box [indexMin, indexMin+dims-1].
  std::vector<glm::dvec3> worldCorners() const;
  // The axis-aligned world box around worldCorners() (min, max).
  std::pair<glm::dvec3, glm::dvec3> worldBounds() const;
};

// gridName empty: "density", else the first scalar float grid that is not a level set.
// emissionGrid: a second grid sampled onto the same block (through its own transform; the
// block covers both grids' active boxes). Throws Error(InvalidVolume / VolumeTooLarge /
// NotFound) naming the file and the reason.
Volume loadVolume(const std::filesystem::path& file, const std::string& gridName = "",
                  std::uint64_t maxBytes = kDefaultMaxVolumeBytes, const std::string& emissionGrid = "");

}  // namespace haze
