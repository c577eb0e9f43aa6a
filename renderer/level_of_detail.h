// Levels of detail: which level of a volume a render uses (docs/RENDERING.md, "Levels of
// detail"). Level L averages (2^L)^3 voxels of the file's grid (coarserLevel). The camera pass
// marches the coarsest level its pixels cannot resolve, each light map the coarsest its texels
// cannot; none finer than the base level, the finest that fits the GPU memory budget.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <vector>

#include "scene.h"
#include "volume.h"

namespace haze {

// The GPU memory a volume may take unless configured (HAZE_GPU_VOLUME_MB).
inline constexpr std::uint64_t kDefaultGpuVolumeBytes = 2048ull << 20;

// What the choice needs of a volume's level 0.
struct VolumeShape {
  glm::dvec3 worldMin{0}, worldMax{0};
  double voxelWorld = 1;  // the longest voxel edge, world units
};
VolumeShape shapeOf(const Volume& level0);

// The camera a scene without one gets: framed on the level-0 box, the same at every level.
Camera sceneCamera(const Scene& scene, const VolumeShape& shape);

// quality.lod when the scene gives one; else the coarsest level whose voxel edge is at most
// 1 / quality.pixelVoxels of a pixel's footprint where the view meets the box (0 from inside it)
// and at most a view step (the box diagonal / view_steps), so that a render converges to the
// file's own grid as its steps grow.
int wantedLevel(const VolumeShape& shape, const Scene& scene);

// What a level takes on the GPU as Renderer::upload lays it out (dense when the box fits 2048
// voxels a side and kDenseLayoutMaxBytes, else the brick atlas), estimated from its bricks.
std::uint64_t gpuBytesEstimate(const Volume& volume);

// `volume` coarsened to `level`, then further while gpuBytesEstimate exceeds `gpuBudgetBytes`
// (and the level is under Quality::kMaxLevel).
Volume coarsenTo(Volume volume, int level, std::uint64_t gpuBudgetBytes);

// The level light `index`'s map reads, never finer than `baseLevel` (the finest that fits the
// budget): for a sun, the coarsest level whose voxels fit quality.pixelVoxels times across a
// texel (the box's longest world extent over map_size) and whose voxel edge is at most a light
// step (the box diagonal / light_steps); for a point or spot light the base
// level, since its texels shrink toward the light. It depends only on what the map's cache key
// holds, so a camera move never changes it.
int mapLevel(const VolumeShape& shape, const Scene& scene, int index, int baseLevel);

// The levels a render of `scene` reads: the view's, each light's map's (afm only), and the
// set of them.
struct LevelPlan {
  int view = 0;
  std::vector<int> maps;
  std::set<int> levels;
};
LevelPlan planLevels(const VolumeShape& shape, const Scene& scene, int baseLevel);

// The levels `finest` is coarsened to, each from the one before (`levels` all at least
// finest.level).
std::map<int, Volume> coarsenLevels(Volume finest, const std::set<int>& levels, std::uint64_t gpuBudgetBytes);

}  // namespace haze
