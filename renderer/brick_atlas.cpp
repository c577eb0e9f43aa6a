// The brick atlas; see brick_atlas.h.
#include "brick_atlas.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "error.h"
#include "passes.h"

namespace haze {
using pass::uploadBox;
using pass::voxelTexture;

BrickAtlas::BrickAtlas(std::size_t mostBricks, bool emits, const std::string& file) : emits_(emits) {
  GLint max3d = 0;
  glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max3d);
  const std::uint64_t perSide = std::min(max3d / kBrick, (1 << kPositionBits) - 1);
  const std::uint64_t most = mostBricks + 1;
  size_.x = int(std::min<std::uint64_t>(perSide, std::uint64_t(std::ceil(std::cbrt(double(most))))));
  size_.y = int(std::min<std::uint64_t>(perSide, (most + size_.x - 1) / size_.x));
  slabBricks_ = std::size_t(size_.x) * size_.y;
  size_.z = int((most + slabBricks_ - 1) / slabBricks_);
  if (std::uint64_t(size_.z) > perSide)
    throw Error(ErrorCode::VolumeTooLarge, file,
                std::to_string(mostBricks) + " occupied blocks of 8^3 voxels; this GPU's brick atlas holds at most " +
                    std::to_string(perSide * perSide * perSide) + " (a coarser level of detail has fewer)");
  density = voxelTexture(size_ * kBrick);
  if (emits_) emission = voxelTexture(size_ * kBrick);
  // Bricks after the last that a slab stages keep whatever it held before: no block points there.
  slabDensity_.resize(slabBricks_ * kBrickValues);
  if (emits_) slabEmission_.resize(slabDensity_.size());
  const std::vector<float> zeros(kBrickValues, 0.0f);
  constants_[{0.0f, 0.0f}] = store(zeros.data(), zeros.data());  // position 0: every empty block
}

std::uint32_t BrickAtlas::add(const float* density, const float* emission) {
  const float e = emits_ ? emission[0] : 0.0f;
  const bool constant = std::all_of(density, density + kBrickValues, [&](float v) { return v == density[0]; }) &&
                        (!emits_ || std::all_of(emission, emission + kBrickValues, [&](float v) { return v == e; }));
  if (!constant) return store(density, emission);
  auto [it, added] = constants_.try_emplace({density[0], e}, 0);
  if (added) it->second = store(density, emission);
  return it->second;
}

std::uint32_t BrickAtlas::store(const float* density, const float* emission) {
  if (count_ > slabFirst_ && count_ % slabBricks_ == 0) flush();
  const std::uint32_t slot = count_++;
  const glm::ivec3 at(int(slot % size_.x), int(slot / size_.x % size_.y), int(slot / slabBricks_));
  const int rowTexels = size_.x * kBrick, slabRows = size_.y * kBrick;
  for (int z = 0; z < kBrick; ++z)
    for (int y = 0; y < kBrick; ++y) {
      const std::size_t row = (std::size_t(z) * slabRows + at.y * kBrick + y) * rowTexels + at.x * kBrick;
      const int from = (z * kBrick + y) * kBrick;
      std::memcpy(&slabDensity_[row], density + from, kBrick * sizeof(float));
      if (emits_) std::memcpy(&slabEmission_[row], emission + from, kBrick * sizeof(float));
    }
  return std::uint32_t(at.x) | std::uint32_t(at.y) << kPositionBits | std::uint32_t(at.z) << (2 * kPositionBits);
}

void BrickAtlas::flush() {
  const glm::ivec3 slab(size_.x * kBrick, size_.y * kBrick, kBrick);
  const int z = int(slabFirst_ / slabBricks_) * kBrick;
  uploadBox(density, glm::ivec3(0, 0, z), slab, slabDensity_.data());
  if (emits_) uploadBox(emission, glm::ivec3(0, 0, z), slab, slabEmission_.data());
  slabFirst_ = count_;
}

void BrickAtlas::finish() {
  if (count_ > slabFirst_) flush();
}

std::uint64_t BrickAtlas::bytes() const {
  const glm::u64vec3 texels(size_ * kBrick);
  return texels.x * texels.y * texels.z * sizeof(float) * (emits_ ? 2 : 1);
}

}  // namespace haze
