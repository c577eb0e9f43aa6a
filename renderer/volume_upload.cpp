// Volume upload: the dense density (and emission) block and the empty-space block maxima as
// 3D textures.
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>

#include <glm/gtc/matrix_transform.hpp>

#include "error.h"
#include "passes.h"

namespace haze {
namespace {

using namespace pass;

// A dense R32F voxel block for trilinear sampling: voxel n at texel n, clamped at the edges.
Texture voxelTexture(glm::ivec3 dims, const float* voxels) {
  Texture texture = createTexture(GL_TEXTURE_3D);
  glTextureStorage3D(texture.name(), 1, GL_R32F, dims.x, dims.y, dims.z);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTextureSubImage3D(texture.name(), 0, 0, 0, 0, dims.x, dims.y, dims.z, GL_RED, GL_FLOAT, voxels);
  for (GLenum wrap : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
    glTextureParameteri(texture.name(), wrap, GL_CLAMP_TO_EDGE);
  glTextureParameteri(texture.name(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTextureParameteri(texture.name(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  return texture;
}

}  // namespace

GpuVolume Renderer::upload(const Volume& volume) const {
  GpuVolume gpu;
  auto textures = std::make_shared<VolumeTextures>();
  std::vector<float> blockMax(1, 0.0f);
  std::vector<float> density(1, 0.0f);
  if (!volume.empty()) {
    GLint max3d = 0;
    glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max3d);
    if (glm::any(glm::greaterThan(volume.dims, glm::ivec3(max3d))))
      throw Error(ErrorCode::VolumeTooLarge, volume.file,
                  "the dense block is " + std::to_string(volume.dims.x) + "x" + std::to_string(volume.dims.y) + "x" +
                      std::to_string(volume.dims.z) + " voxels; this GPU's 3D textures are at most " +
                      std::to_string(max3d) + " per side");
    gpu.empty = false;
    gpu.dims = volume.dims;
    glm::dmat4 indexFromVoxel = glm::translate(glm::dmat4(1.0), glm::dvec3(volume.indexMin));
    glm::dmat4 worldFromVoxel = volume.worldFromIndex * indexFromVoxel;
    glm::dvec3 centreVoxel = 0.5 * glm::dvec3(volume.dims - 1);
    gpu.originWorld = glm::dvec3(worldFromVoxel * glm::dvec4(centreVoxel, 1.0));
    gpu.voxelFromLocal = glm::inverse(worldFromVoxel) * glm::translate(glm::dmat4(1.0), gpu.originWorld);
    for (const auto& c : volume.worldCorners()) gpu.cornersLocal.push_back(c - gpu.originWorld);
    std::tie(gpu.worldMin, gpu.worldMax) = volume.worldBounds();
    gpu.diagonalWorld = glm::length(gpu.cornersLocal[7] - gpu.cornersLocal[0]);
    // Block b covers voxel coordinates [b*B, (b+1)*B]: every voxel a trilinear sample there reads.
    gpu.blocks = glm::max(glm::ivec3(1), (volume.dims - 1 + kBlock - 1) / kBlock);
    blockMax.assign(std::size_t(gpu.blocks.x) * gpu.blocks.y * gpu.blocks.z, 0.0f);
    for (int z = 0; z < volume.dims.z; ++z)
      for (int y = 0; y < volume.dims.y; ++y)
        for (int x = 0; x < volume.dims.x; ++x) {
          const std::size_t at = (std::size_t(z) * volume.dims.y + y) * volume.dims.x + x;
          float d = volume.density[at];
          // An emitting voxel keeps its block from being skipped, however thin the medium.
          if (!volume.emission.empty() && volume.emission[at] > 0) d = std::max(d, 1e-30f);
          if (d == 0) continue;
          glm::ivec3 v(x, y, z);
          glm::ivec3 hi = glm::min(v / kBlock, gpu.blocks - 1);
          glm::ivec3 lo = glm::max((v - 1) / kBlock, glm::ivec3(0));
          lo = glm::min(lo, hi);
          for (int bz = lo.z; bz <= hi.z; ++bz)
            for (int by = lo.y; by <= hi.y; ++by)
              for (int bx = lo.x; bx <= hi.x; ++bx) {
                float& m = blockMax[(std::size_t(bz) * gpu.blocks.y + by) * gpu.blocks.x + bx];
                m = std::max(m, d);
              }
        }
  }
  textures->density = voxelTexture(gpu.dims, gpu.empty ? density.data() : volume.density.data());
  textures->blockMax = createTexture(GL_TEXTURE_3D);
  glTextureStorage3D(textures->blockMax.name(), 1, GL_R32F, gpu.blocks.x, gpu.blocks.y, gpu.blocks.z);
  glTextureSubImage3D(textures->blockMax.name(), 0, 0, 0, 0, gpu.blocks.x, gpu.blocks.y, gpu.blocks.z, GL_RED, GL_FLOAT,
                      blockMax.data());
  glTextureParameteri(textures->blockMax.name(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(textures->blockMax.name(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  gpu.bytes = (std::uint64_t(gpu.dims.x) * gpu.dims.y * gpu.dims.z + blockMax.size()) * sizeof(float);
  if (!gpu.empty && !volume.emission.empty()) {
    textures->emission = voxelTexture(gpu.dims, volume.emission.data());
    gpu.emits = true;
    gpu.bytes += std::uint64_t(gpu.dims.x) * gpu.dims.y * gpu.dims.z * sizeof(float);
  }
  checkGl("volume upload");
  gpu.textures = std::move(textures);
  return gpu;
}

}  // namespace haze
