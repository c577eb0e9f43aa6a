// Volume upload: the block table (each 8^3 block's largest density and where its voxels are)
// as a texture buffer, and the voxels either as one dense 3D texture per grid or, sparse, as an
// atlas of the occupied blocks' bricks (brick_atlas.h; docs/RENDERING.md, "Volume layout").
#include <algorithm>
#include <optional>

#include <glm/gtc/matrix_transform.hpp>

#include "brick_atlas.h"
#include "error.h"
#include "passes.h"

namespace haze {
namespace {

using namespace pass;

static_assert(kBlock == kBrick, "a block of the table is a brick of the loader's grid");

// The grid as one dense block of voxels.
Texture denseTexture(const BrickGrid& grid) {
  Texture texture = voxelTexture(grid.dims());
  uploadBox(texture, glm::ivec3(0), grid.dims(), grid.dense().data());
  return texture;
}

// An atlas brick holds block b's voxels 8b .. 8b + 8 on each axis: every voxel a trilinear
// sample inside the block reads, so hardware filtering in the atlas is exact.
constexpr int kAtlasBrick = BrickAtlas::kBrick;
static_assert(kAtlasBrick == kBlock + 1);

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
  // Whether `grids` dense textures of `dims` voxels fit this GPU's 3D textures and the dense
  // layout's budget.
  auto fitsDense = [max3d](glm::ivec3 dims, std::uint64_t grids) {
    return glm::all(glm::lessThanEqual(dims, glm::ivec3(max3d))) &&
           std::uint64_t(dims.x) * dims.y * dims.z * sizeof(float) * grids <= kDenseLayoutMaxBytes;
  };
  const bool emits = volume.emits();
  // An emission grid on a lattice of its own gets a dense texture of its own, when one fits;
  // the density's blocks then carry only where it glows.
  const Volume::Lattice* lattice = emits && volume.emissionLattice ? &*volume.emissionLattice : nullptr;
  if (lattice && !fitsDense(lattice->values.dims(), 1)) lattice = nullptr;
  const bool emissionInBlocks = emits && !lattice;
  const bool denseFits = fitsDense(volume.dims, emissionInBlocks ? 2 : 1);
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

    std::optional<BrickAtlas> atlas;
    if (gpu.sparse) atlas.emplace(touched.size(), emissionInBlocks, volume.file);
    std::vector<float> density(BrickAtlas::kBrickValues), emission(BrickAtlas::kBrickValues, 0.0f);
    for (std::uint32_t index : touched) {
      const glm::ivec3 b(int(index % gpu.blocks.x), int(index / gpu.blocks.x % gpu.blocks.y),
                         int(index / (std::size_t(gpu.blocks.x) * gpu.blocks.y)));
      gatherBlock(volume.density, b, density.data());
      const bool glows = emits && gatherBlock(volume.emission, b, emission.data());
      float most = *std::max_element(density.begin(), density.end());
      if (glows) most = std::max(most, 1e-30f);  // an emitting block is never skipped, however thin
      table[index] = glm::uvec2(glm::floatBitsToUint(most), atlas ? atlas->add(density.data(), emission.data()) : 0u);
    }
    if (atlas) {
      atlas->finish();
      gpu.bricks = atlas->bricks();
      gpu.atlasTexel = atlas->texel();
      gpu.bytes = atlas->bytes();
      textures->density = std::move(atlas->density);
      textures->emission = std::move(atlas->emission);
    } else {
      textures->density = denseTexture(volume.density);
      if (emissionInBlocks) textures->emission = denseTexture(volume.emission);
      gpu.bytes = std::uint64_t(volume.dims.x) * volume.dims.y * volume.dims.z * sizeof(float) * (emissionInBlocks ? 2 : 1);
    }
    if (lattice) {
      const glm::ivec3 latticeDims = lattice->values.dims();
      textures->emission = denseTexture(lattice->values);
      gpu.bytes += std::uint64_t(latticeDims.x) * latticeDims.y * latticeDims.z * sizeof(float);
      // density voxel -> density index -> world -> emission index -> emission voxel -> texture
      gpu.emissionTexFromVoxel = glm::scale(glm::dmat4(1.0), 1.0 / glm::dvec3(latticeDims)) *
                                 glm::translate(glm::dmat4(1.0), glm::dvec3(0.5) - glm::dvec3(lattice->indexMin)) *
                                 glm::inverse(lattice->worldFromIndex) * volume.worldFromIndex *
                                 glm::translate(glm::dmat4(1.0), glm::dvec3(volume.indexMin));
    }
    gpu.emits = emits;
    gpu.maxEmission = volume.maxEmission;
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
