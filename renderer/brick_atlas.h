// The sparse volume layout (internal to renderer/): each occupied 8^3 block's 9^3 voxels as a
// brick of one 3D texture per grid, staged and uploaded a z-slab of bricks at a time, bricks of
// one constant value stored once (docs/RENDERING.md, "Volume layout").
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "gl.h"

namespace haze {

class BrickAtlas {
 public:
  static constexpr int kBrick = 9;  // texels a brick's edge: a block's voxels 8b .. 8b + 8
  static constexpr int kBrickValues = kBrick * kBrick * kBrick;
  static constexpr int kPositionBits = 10;  // the block table packs a brick's position as 3 x 10 bits

  // Room for `mostBricks` bricks (plus the all-zero one, at position 0) of one or two grids.
  // Throws Error(VolumeTooLarge) naming `file` when this GPU's 3D textures cannot hold them.
  BrickAtlas(std::size_t mostBricks, bool emits, const std::string& file);

  // Stores a brick (x fastest; `emission` ignored without an emission grid) and returns its
  // packed position for the block table.
  std::uint32_t add(const float* density, const float* emission);
  // Uploads what is staged; call once, after the last add.
  void finish();

  Texture density, emission;  // emission: empty without an emission grid
  glm::vec3 texel() const { return 1.0f / glm::vec3(size_ * kBrick); }  // 1 / the size in texels
  std::uint64_t bricks() const { return count_; }
  std::uint64_t bytes() const;

 private:
  std::uint32_t store(const float* density, const float* emission);
  void flush();

  bool emits_;
  glm::ivec3 size_{1};  // in bricks
  std::size_t slabBricks_ = 1;
  std::vector<float> slabDensity_, slabEmission_;  // one z-slab of bricks
  std::uint32_t count_ = 0, slabFirst_ = 0;
  std::map<std::pair<float, float>, std::uint32_t> constants_;  // (density, emission) -> position
};

}  // namespace haze
