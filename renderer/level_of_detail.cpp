// Level-of-detail choice; see level_of_detail.h.
#include "level_of_detail.h"

#include <algorithm>
#include <cmath>

#include "renderer.h"

namespace haze {
namespace {

// The coarsest level whose voxel edge is at most `span` voxels of level 0: floor(log2(span)),
// 0 below 2, at most Quality::kMaxLevel.
int levelForSpan(double span) {
  return span >= 2 ? std::min(Quality::kMaxLevel, int(std::floor(std::log2(span)))) : 0;
}

}  // namespace

VolumeShape shapeOf(const Volume& level0) {
  VolumeShape shape;
  std::tie(shape.worldMin, shape.worldMax) = level0.worldBounds();
  shape.voxelWorld = level0.voxelWorld();
  return shape;
}

Camera sceneCamera(const Scene& scene, const VolumeShape& shape) {
  return scene.camera ? *scene.camera : frameCamera(shape.worldMin, shape.worldMax);
}

int wantedLevel(const VolumeShape& shape, const Scene& scene) {
  if (scene.quality.lod != Quality::kAutoLevel) return scene.quality.lod;
  const Camera camera = sceneCamera(scene, shape);
  const glm::dvec3 nearest = glm::clamp(camera.position, shape.worldMin, shape.worldMax);
  const double distance = glm::length(camera.position - nearest);
  const double pixelAngle = 2 * std::tan(glm::radians(camera.fovYDeg) / 2) / scene.output.height;
  const double footprint = distance * pixelAngle;
  const double viewStep = glm::length(shape.worldMax - shape.worldMin) / scene.quality.viewSteps;
  return levelForSpan(std::min(footprint / scene.quality.pixelVoxels, viewStep) / shape.voxelWorld);
}

std::uint64_t gpuBytesEstimate(const Volume& volume) {
  // An emission grid on a lattice of its own is a dense texture beside the density's voxels.
  std::uint64_t lattice = 0;
  if (volume.emits() && volume.emissionLattice) {
    const glm::u64vec3 own(volume.emissionLattice->values.dims());
    lattice = own.x * own.y * own.z * sizeof(float);
  }
  const std::uint64_t grids = volume.emits() && !lattice ? 2 : 1;
  const glm::u64vec3 dims(volume.dims);
  const std::uint64_t dense = dims.x * dims.y * dims.z * sizeof(float) * grids;
  const std::uint64_t table = BrickGrid::indexBytes(volume.dims) * 2;  // 8 bytes a block
  if (glm::all(glm::lessThanEqual(volume.dims, glm::ivec3(2048))) && dense <= kDenseLayoutMaxBytes) return dense + table + lattice;
  const std::uint64_t bricks = volume.density.brickCount() + (lattice ? 0 : volume.emission.brickCount()) + 1;
  return bricks * (kBrick + 1) * (kBrick + 1) * (kBrick + 1) * sizeof(float) * grids + table + lattice;
}

Volume coarsenTo(Volume volume, int level, std::uint64_t gpuBudgetBytes) {
  while (volume.level < Quality::kMaxLevel &&
         (volume.level < level || gpuBytesEstimate(volume) > gpuBudgetBytes))
    volume = coarserLevel(volume);
  return volume;
}

int mapLevel(const VolumeShape& shape, const Scene& scene, int index, int baseLevel) {
  if (scene.lights[index].type != LightType::Directional) return baseLevel;
  const glm::dvec3 extent = shape.worldMax - shape.worldMin;
  const double texel = std::max({extent.x, extent.y, extent.z}) / scene.quality.mapSize;
  const double lightStep = glm::length(extent) / scene.quality.lightSteps;
  return std::max(levelForSpan(std::min(texel / scene.quality.pixelVoxels, lightStep) / shape.voxelWorld), baseLevel);
}

LevelPlan planLevels(const VolumeShape& shape, const Scene& scene, int baseLevel) {
  LevelPlan plan;
  plan.view = std::max(wantedLevel(shape, scene), baseLevel);
  if (scene.method == Method::Afm)  // a dark light builds no map: it asks for no level of its own
    for (int i = 0; i < int(scene.lights.size()); ++i)
      plan.maps.push_back(scene.lights[i].dark() ? plan.view : mapLevel(shape, scene, i, baseLevel));
  plan.levels.insert(plan.maps.begin(), plan.maps.end());
  plan.levels.insert(plan.view);
  return plan;
}

std::map<int, Volume> coarsenLevels(Volume finest, const std::set<int>& levels, std::uint64_t gpuBudgetBytes) {
  std::map<int, Volume> out;
  const Volume* previous = nullptr;
  for (int level : levels) {
    Volume volume = previous ? coarsenTo(coarserLevel(*previous), level, gpuBudgetBytes)
                             : coarsenTo(std::move(finest), level, gpuBudgetBytes);
    previous = &(out[level] = std::move(volume));
  }
  return out;
}

}  // namespace haze
