// Volume upload: the block table (each 8^3 block's largest density and where its voxels are)
// as a texture buffer, and the voxels either as one dense 3D texture per grid or, sparse, as an
// atlas of the occupied blocks' bricks (docs/RENDERING.md, "Volume layout").
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>

#include <glm/gtc/matrix_transform.hpp>

#include "error.h"
#include "passes.h"

namespace haze {
namespace {

using namespace pass;

static_assert(kBlock == kBrick, "a block of the table is a brick of the loader's grid");

// A voxel texture for trilinear sampling, clamped at the edges, uploaded later.
Texture voxelTexture(glm::ivec3 dims) {
  Texture texture = createTexture(GL_TEXTURE_3D);
  glTextureStorage3D(texture.name(), 1, GL_R32F, dims.x, dims.y, dims.z);
  for (GLenum wrap : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
    glTextureParameteri(texture.name(), wrap, GL_CLAMP_TO_EDGE);
  glTextureParameteri(texture.name(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTextureParameteri(texture.name(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  return texture;
}

void uploadBox(const Texture& texture, glm::ivec3 at, glm::ivec3 size, const float* voxels) {
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTextureSubImage3D(texture.name(), 0, at.x, at.y, at.z, size.x, size.y, size.z, GL_RED, GL_FLOAT, voxels);
}

// The grid as one dense block of voxels.
Texture denseTexture(const BrickGrid& grid) {
  Texture texture = voxelTexture(grid.dims());
  uploadBox(texture, glm::ivec3(0), grid.dims(), grid.dense().data());
  return texture;
}

// An atlas brick holds block b's voxels 8b .. 8b + 8 on each axis: every voxel a trilinear
// sample inside the block reads, so hardware filtering in the atlas is exact.
constexpr int kAtlasBrick = kBlock + 1;
constexpr int kAtlasBrickValues = kAtlasBrick * kAtlasBrick * kAtlasBrick;
constexpr int kSlotBits = 10;  // the table packs an atlas position as 3 x 10 bits

// Block b's 9^3 values of `grid`, x fastest: its own brick copied, the far faces from the
// neighbours. False when all are zero.
bool gatherBlock(const BrickGrid& grid, glm::ivec3 b, float* out) {
  const float* own = grid.brick(b);
  bool any = false;
  for (int z = 0; z < kAtlasBrick; ++z)
    for (int y = 0; y < kAtlasBrick; ++y)
      for (int x = 0; x < kAtlasBrick; ++x) {
        float v = x < kBrick && y < kBrick && z < kBrick
                      ? (own ? own[(z * kBrick + y) * kBrick + x] : 0.0f)
                      : grid.at(b * kBrick + glm::ivec3(x, y, z));
        out[(z * kAtlasBrick + y) * kAtlasBrick + x] = v;
        any = any || v != 0;
      }
  return any;
}

// Whether block b reads any stored brick of `grid` (its own or a +x/+y/+z neighbour).
bool blockTouches(const BrickGrid& grid, glm::ivec3 b) {
  for (int i = 0; i < 8; ++i)
    if (grid.brick(b + glm::ivec3(i & 1, (i >> 1) & 1, i >> 2))) return true;
  return false;
}

std::string dimsText(glm::ivec3 d) {
  return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

}  // namespace

GpuVolume Renderer::upload(const Volume& volume) const {
  GpuVolume gpu;
  gpu.level = volume.level;
  auto textures = std::make_shared<VolumeTextures>();
  std::vector<glm::uvec2> table(1, glm::uvec2(0));  // per block: (max density bits, atlas position)
  if (!volume.empty()) {
    gpu.empty = false;
    gpu.dims = volume.dims;
    glm::dmat4 indexFromVoxel = glm::translate(glm::dmat4(1.0), glm::dvec3(volume.indexMin));
    glm::dmat4 worldFromVoxel = volume.worldFromIndex * indexFromVoxel;
    glm::dvec3 centreVoxel = 0.5 * glm::dvec3(volume.dims - 1);
    gpu.originWorld = volume.frameOrigin.value_or(glm::dvec3(worldFromVoxel * glm::dvec4(centreVoxel, 1.0)));
    gpu.voxelFromLocal = glm::inverse(worldFromVoxel) * glm::translate(glm::dmat4(1.0), gpu.originWorld);
    for (const auto& c : volume.worldCorners()) gpu.cornersLocal.push_back(c - gpu.originWorld);
    std::tie(gpu.worldMin, gpu.worldMax) = volume.worldBounds();
    gpu.diagonalWorld = glm::length(gpu.cornersLocal[7] - gpu.cornersLocal[0]);
    // Block b covers voxel coordinates [b*B, (b+1)*B]: every voxel a trilinear sample there reads.
    gpu.blocks = glm::max(glm::ivec3(1), (volume.dims - 1 + kBlock - 1) / kBlock);
  }
  const std::uint64_t blockCount = std::uint64_t(gpu.blocks.x) * gpu.blocks.y * gpu.blocks.z;
  GLint maxBuffer = 0, max3d = 0;
  glGetIntegerv(GL_MAX_TEXTURE_BUFFER_SIZE, &maxBuffer);
  glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max3d);
  if (blockCount > std::uint64_t(maxBuffer))
    throw Error(ErrorCode::VolumeTooLarge, volume.file,
                "its box of " + dimsText(volume.dims) + " voxels has " + std::to_string(blockCount) +
                    " blocks of 8^3; this GPU's block table holds at most " + std::to_string(maxBuffer) +
                    " (a coarser level of detail has 8 times fewer)");
  const bool emits = volume.emits();
  const bool denseFits = glm::all(glm::lessThanEqual(volume.dims, glm::ivec3(max3d))) &&
                         std::uint64_t(volume.dims.x) * volume.dims.y * volume.dims.z * sizeof(float) * (emits ? 2 : 1) <=
                             kDenseLayoutMaxBytes;
  gpu.sparse = !gpu.empty && (tuning.layout == VolumeLayout::Sparse || (tuning.layout == VolumeLayout::Auto && !denseFits));
  if (!gpu.empty && !gpu.sparse && !denseFits && !glm::all(glm::lessThanEqual(volume.dims, glm::ivec3(max3d))))
    throw Error(ErrorCode::VolumeTooLarge, volume.file,
                "the dense layout of " + dimsText(volume.dims) + " voxels exceeds this GPU's 3D textures (" +
                    std::to_string(max3d) + " per side)");

  if (!gpu.empty) {
    table.assign(blockCount, glm::uvec2(0));
    // The blocks that read any stored brick; the rest are zero.
    std::vector<std::uint32_t> touched;
    for (int z = 0; z < gpu.blocks.z; ++z)
      for (int y = 0; y < gpu.blocks.y; ++y)
        for (int x = 0; x < gpu.blocks.x; ++x)
          if (blockTouches(volume.density, {x, y, z}) || (emits && blockTouches(volume.emission, {x, y, z})))
            touched.push_back(std::uint32_t((std::size_t(z) * gpu.blocks.y + y) * gpu.blocks.x + x));

    // Sparse: an atlas of bricks, slot 0 all zeros, bricks of one constant value stored once.
    const int perSide = std::min(max3d / kAtlasBrick, (1 << kSlotBits) - 1);
    const std::uint64_t mostSlots = touched.size() + 1;
    glm::ivec3 atlas(1);
    if (gpu.sparse) {
      atlas.x = int(std::min<std::uint64_t>(perSide, std::ceil(std::cbrt(double(mostSlots)))));
      atlas.y = int(std::min<std::uint64_t>(perSide, (mostSlots + atlas.x - 1) / atlas.x));
      atlas.z = int((mostSlots + std::uint64_t(atlas.x) * atlas.y - 1) / (std::uint64_t(atlas.x) * atlas.y));
      if (atlas.z > perSide)
        throw Error(ErrorCode::VolumeTooLarge, volume.file,
                    std::to_string(touched.size()) + " occupied blocks of 8^3 voxels; this GPU's brick atlas holds at most " +
                        std::to_string(std::uint64_t(perSide) * perSide * perSide) + " (a coarser level of detail has fewer)");
      gpu.atlasTexel = 1.0f / glm::vec3(atlas * kAtlasBrick);
      textures->density = voxelTexture(atlas * kAtlasBrick);
      if (emits) textures->emission = voxelTexture(atlas * kAtlasBrick);
    }
    // One z-slab of atlas bricks is staged at a time.
    const std::size_t slabSlots = std::size_t(atlas.x) * atlas.y;
    const glm::ivec3 slabTexels(atlas.x * kAtlasBrick, atlas.y * kAtlasBrick, kAtlasBrick);
    std::vector<float> slabDensity, slabEmission;
    std::uint32_t slots = 0, slabFirst = 0;
    auto flushSlab = [&] {
      if (slots == slabFirst) return;
      const glm::ivec3 at(0, 0, int(slabFirst / slabSlots) * kAtlasBrick);
      uploadBox(textures->density, at, slabTexels, slabDensity.data());
      if (emits) uploadBox(textures->emission, at, slabTexels, slabEmission.data());
      slabFirst = slots;
    };
    // Atlas bricks no block points to (after the last) keep whatever the slab held before.
    if (gpu.sparse) {
      slabDensity.resize(std::size_t(slabTexels.x) * slabTexels.y * slabTexels.z);
      if (emits) slabEmission.resize(slabDensity.size());
    }
    auto newSlot = [&](const float* density, const float* emission) {
      if (slots % slabSlots == 0) flushSlab();
      const std::uint32_t slot = slots++;
      const glm::ivec3 inSlab(int(slot % atlas.x), int(slot / atlas.x % atlas.y), 0);
      for (int z = 0; z < kAtlasBrick; ++z)
        for (int y = 0; y < kAtlasBrick; ++y) {
          std::size_t row = (std::size_t(z) * slabTexels.y + inSlab.y * kAtlasBrick + y) * slabTexels.x + inSlab.x * kAtlasBrick;
          std::memcpy(&slabDensity[row], density + (z * kAtlasBrick + y) * kAtlasBrick, kAtlasBrick * sizeof(float));
          if (emits) std::memcpy(&slabEmission[row], emission + (z * kAtlasBrick + y) * kAtlasBrick, kAtlasBrick * sizeof(float));
        }
      const glm::uvec3 p(slot % atlas.x, slot / atlas.x % atlas.y, slot / slabSlots);
      return p.x | p.y << kSlotBits | p.z << (2 * kSlotBits);
    };
    std::map<std::pair<float, float>, std::uint32_t> constants;  // (density, emission) -> packed slot
    std::vector<float> density(kAtlasBrickValues), emission(kAtlasBrickValues, 0.0f);
    if (gpu.sparse) constants[{0.0f, 0.0f}] = newSlot(density.data(), emission.data());
    for (std::uint32_t index : touched) {
      const glm::ivec3 b(int(index % gpu.blocks.x), int(index / gpu.blocks.x % gpu.blocks.y),
                         int(index / (std::size_t(gpu.blocks.x) * gpu.blocks.y)));
      gatherBlock(volume.density, b, density.data());
      bool glows = emits && gatherBlock(volume.emission, b, emission.data());
      float most = *std::max_element(density.begin(), density.end());
      if (glows) most = std::max(most, 1e-30f);  // an emitting block is never skipped, however thin
      std::uint32_t packed = 0;
      if (gpu.sparse) {
        const bool constant = std::all_of(density.begin(), density.end(), [&](float v) { return v == density[0]; }) &&
                              std::all_of(emission.begin(), emission.end(), [&](float v) { return v == emission[0]; });
        if (!constant) packed = newSlot(density.data(), emission.data());
        else if (auto it = constants.find({density[0], emission[0]}); it != constants.end()) packed = it->second;
        else packed = constants[{density[0], emission[0]}] = newSlot(density.data(), emission.data());
      }
      table[index] = glm::uvec2(glm::floatBitsToUint(most), packed);
    }
    flushSlab();
    gpu.bricks = slots;
    if (!gpu.sparse) {
      textures->density = denseTexture(volume.density);
      if (emits) textures->emission = denseTexture(volume.emission);
    }
    const glm::ivec3 texels = gpu.sparse ? atlas * kAtlasBrick : volume.dims;
    gpu.bytes = std::uint64_t(texels.x) * texels.y * texels.z * sizeof(float) * (emits ? 2 : 1);
    gpu.emits = emits;
  } else {
    textures->density = voxelTexture(glm::ivec3(1));
    float zero = 0;
    uploadBox(textures->density, glm::ivec3(0), glm::ivec3(1), &zero);
  }
  textures->blockTableData = createBuffer(GLsizeiptr(table.size() * sizeof(glm::uvec2)), table.data(), 0);
  textures->blockTable = createTexture(GL_TEXTURE_BUFFER);
  glTextureBuffer(textures->blockTable.name(), GL_RG32UI, textures->blockTableData.name());
  gpu.bytes += table.size() * sizeof(glm::uvec2);
  checkGl("volume upload");
  gpu.textures = std::move(textures);
  return gpu;
}

}  // namespace haze
