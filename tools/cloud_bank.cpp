// The procedural cloud bank; see cloud_bank.h.
#include "cloud_bank.h"

#include <openvdb/openvdb.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace haze {
namespace {

// Value noise in [0, 1] on a lattice of `cell` voxels, smoothly interpolated.
float hashNoise(glm::ivec3 p, std::uint32_t seed) {
  std::uint32_t h = seed ^ std::uint32_t(p.x) * 0x8da6b343u ^ std::uint32_t(p.y) * 0xd8163841u ^ std::uint32_t(p.z) * 0xcb1ab31fu;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return float(h & 0xFFFFFF) / float(0xFFFFFF);
}

float valueNoise(glm::vec3 p, std::uint32_t seed) {
  glm::vec3 f = glm::floor(p), t = p - f;
  t = t * t * (3.0f - 2.0f * t);
  glm::ivec3 i(f);
  float corners[8];
  for (int c = 0; c < 8; ++c) corners[c] = hashNoise(i + glm::ivec3(c & 1, (c >> 1) & 1, c >> 2), seed);
  auto lerp = [](float a, float b, float w) { return a + (b - a) * w; };
  float x00 = lerp(corners[0], corners[1], t.x), x10 = lerp(corners[2], corners[3], t.x);
  float x01 = lerp(corners[4], corners[5], t.x), x11 = lerp(corners[6], corners[7], t.x);
  return lerp(lerp(x00, x10, t.y), lerp(x01, x11, t.y), t.z);
}

}  // namespace

CloudBankStats writeCloudBank(const std::filesystem::path& file, const CloudBankSpec& spec) {
  openvdb::initialize();
  auto grid = openvdb::FloatGrid::create(0.0f);
  grid->setName("density");
  grid->setGridClass(openvdb::GRID_FOG_VOLUME);
  auto accessor = grid->getAccessor();
  std::mt19937 random(spec.seed);
  auto uniform = [&](float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(random); };
  const glm::vec3 size(spec.size);
  for (int c = 0; c < spec.clouds; ++c) {
    // A cloud: a flat base at `base`, a dozen puffs heaped above it.
    const float radius = uniform(8.0f, 24.0f);
    const glm::vec3 centre(uniform(radius * 2, size.x - radius * 2), 0, uniform(radius * 2, size.z - radius * 2));
    const float base = uniform(0.03f, 0.85f) * size.y;
    const int puffs = 6 + int(random() % 10);
    for (int p = 0; p < puffs; ++p) {
      const float r = radius * uniform(0.45f, 1.0f);
      glm::vec3 at = centre + glm::vec3(uniform(-1.6f, 1.6f) * radius, 0, uniform(-1.6f, 1.6f) * radius);
      at.y = std::min(base + r * uniform(0.2f, 1.1f), size.y - r - 1);
      const glm::ivec3 lo = glm::max(glm::ivec3(glm::floor(at - r)), glm::ivec3(int(base), 0, 0));
      const glm::ivec3 hi = glm::min(glm::ivec3(glm::ceil(at + r)), spec.size - 1);
      for (int z = lo.z; z <= hi.z; ++z)
        for (int y = lo.y; y <= hi.y; ++y)
          for (int x = lo.x; x <= hi.x; ++x) {
            const glm::vec3 v(x, y, z);
            const float d2 = glm::dot(v - at, v - at) / (r * r);
            if (d2 >= 1) continue;
            const float noise = 0.55f * valueNoise(v / 9.0f, spec.seed) + 0.45f * valueNoise(v / 3.5f, spec.seed + 7);
            const float density = (1 - d2) * (0.35f + 0.65f * noise);
            if (density < 0.02f) continue;
            const openvdb::Coord coord(x, y, z);
            if (density > accessor.getValue(coord)) accessor.setValue(coord, std::min(density, 1.0f));
          }
    }
  }
  grid->pruneGrid();
  openvdb::io::File out(file.string());
  out.setCompression(openvdb::io::COMPRESS_ACTIVE_MASK |
                     (openvdb::io::Archive::hasBloscCompression() ? openvdb::io::COMPRESS_BLOSC : openvdb::io::COMPRESS_ZIP));
  out.write({grid});
  CloudBankStats stats;
  stats.activeVoxels = grid->activeVoxelCount();
  const openvdb::CoordBBox box = grid->evalActiveVoxelBoundingBox();
  stats.boxMin = glm::ivec3(box.min().x(), box.min().y(), box.min().z());
  stats.boxMax = glm::ivec3(box.max().x(), box.max().y(), box.max().z());
  return stats;
}

}  // namespace haze
