// Loads one scalar grid of an OpenVDB file into sparse bricks on the CPU, and coarsens it into
// levels of detail.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

namespace haze {

// Largest volume accepted by default: its bricks and brick index (volume.cpp), in bytes.
inline constexpr std::uint64_t kDefaultMaxVolumeBytes = 1ull << 30;  // 1 GiB

// A brick's edge, in voxels.
inline constexpr int kBrick = 8;

// A scalar field over a box of voxels, stored sparsely: the box is cut into bricks of kBrick^3
// voxels and only bricks that hold a non-zero value are kept, so memory grows with the occupied
// bricks, not with the box (plus 4 bytes a brick of the box for the index).
class BrickGrid {
 public:
  BrickGrid() = default;
  explicit BrickGrid(glm::ivec3 dims);

  glm::ivec3 dims() const { return dims_; }
  glm::ivec3 bricks() const { return bricks_; }
  std::size_t brickCount() const { return values_.size() / kBrickValues; }
  // 0 outside the box and in bricks not stored.
  float at(glm::ivec3 voxel) const;
  // The voxel's value, storing its brick (zeros) first if needed; `voxel` lies in the box. The
  // last brick used is kept at hand, so runs of voxels in one brick cost no index lookup.
  float& ref(glm::ivec3 voxel);
  // Room for `bricks` bricks in all, so storing them does not move the others.
  void reserve(std::size_t bricks) { values_.reserve(bricks * kBrickValues); }
  // Brick b's kBrick^3 values (x fastest), or nullptr when it is not stored.
  const float* brick(glm::ivec3 b) const;
  std::uint64_t bytes() const;  // what the bricks and the index take
  // Every voxel of the box, x fastest (a dense copy: for small boxes only).
  std::vector<float> dense() const;
  // Calls f(brick coordinate, its values) for every stored brick.
  template <typename F>
  void forEachBrick(F&& f) const {
    for (int z = 0; z < bricks_.z; ++z)
      for (int y = 0; y < bricks_.y; ++y)
        for (int x = 0; x < bricks_.x; ++x)
          if (const float* values = brick({x, y, z})) f(glm::ivec3(x, y, z), values);
  }
  // The index bytes a box of `dims` voxels needs, before any brick is stored.
  static std::uint64_t indexBytes(glm::ivec3 dims);

  static constexpr int kBrickValues = kBrick * kBrick * kBrick;

 private:
  std::size_t slotOf(glm::ivec3 b) const { return (std::size_t(b.z) * bricks_.y + b.y) * bricks_.x + b.x; }
  glm::ivec3 dims_{0}, bricks_{0};
  std::vector<std::int32_t> slots_;  // per brick of the box: its index into values_, or -1
  std::vector<float> values_;        // kBrickValues per stored brick
  glm::ivec3 lastBrick_{-1};         // ref's brick at hand
  std::size_t lastOffset_ = 0;
};

struct GridInfo {
  std::string name;
  std::string type;   // OpenVDB value type, e.g. "float"
  std::string gridClass;
  std::uint64_t activeVoxels = 0;
  bool scalar = false;  // float, double or half values: what a density or emission grid holds
};

// Voxel u of `density` (u = index - indexMin, in [0, dims)) holds the value at index
// coordinate indexMin + u. The box covers the active bounding box plus one voxel of background
// on every side, the support of trilinear interpolation, so sampling outside it gives exactly 0.
// At level of detail L > 0 every voxel is the mean of (2^L)^3 voxels of the file's grid, and
// worldFromIndex maps this level's index coordinates (coarserLevel).
struct Volume {
  std::string file;
  std::string gridName;
  std::vector<GridInfo> grids;           // every grid in the file
  int level = 0;                         // 0: the file's own voxels
  glm::ivec3 indexMin{0};
  glm::ivec3 dims{0};                    // 0 when the grid is empty
  glm::dmat4 worldFromIndex{1.0};        // the grid's affine transform (at this level)
  // The GPU's local frame origin (GpuVolume::originWorld): level 0's box centre, kept by every
  // level, so a light map built on one level is read right by a render of another. Unset: the
  // box centre.
  std::optional<glm::dvec3> frameOrigin;
  BrickGrid density;                     // negative values stored as 0
  float maxDensity = 0;
  std::string emissionGrid;              // empty: no emission grid was asked for
  BrickGrid emission;                    // the emission grid on the same box (empty without one)
  float maxEmission = 0;
  // An emission grid whose transform is not the density's keeps its own voxels too (index
  // indexMin + u at u, one voxel of background around its active box), for the camera pass to
  // sample through its own transform as SPEC §1 asks; `emission` then holds it resampled onto
  // the density's voxels, which marks where the medium glows for the empty-space skip and
  // stands in for it at coarser levels of detail. Level 0 only.
  struct Lattice {
    glm::ivec3 indexMin{0};
    glm::dmat4 worldFromIndex{1.0};
    BrickGrid values;
  };
  std::optional<Lattice> emissionLattice;
  std::uint64_t activeVoxels = 0;        // the file's leaf voxels plus voxels covered by active tiles
  std::vector<std::string> warnings;

  bool empty() const { return maxDensity <= 0 && maxEmission <= 0; }
  bool emits() const { return !emissionGrid.empty() && !empty(); }
  std::uint64_t bytes() const {
    return density.bytes() + emission.bytes() + (emissionLattice ? emissionLattice->values.bytes() : 0);
  }
  // The world length of a voxel's longest edge.
  double voxelWorld() const;
  // The world-space corners of the padded block's voxel-centre box [indexMin, indexMin+dims-1].
  std::vector<glm::dvec3> worldCorners() const;
  // The axis-aligned world box around worldCorners() (min, max).
  std::pair<glm::dvec3, glm::dvec3> worldBounds() const;
};

// gridName empty: "density", else the first scalar float grid that is not a level set.
// emissionGrid: a second grid sampled onto the same box (through its own transform; the box
// covers both grids' active boxes). maxBytes bounds the bricks and their index (Volume::bytes).
// Throws Error(InvalidVolume / VolumeTooLarge / NotFound) naming the file and the reason.
Volume loadVolume(const std::filesystem::path& file, const std::string& gridName = "",
                  std::uint64_t maxBytes = kDefaultMaxVolumeBytes, const std::string& emissionGrid = "");

// The next level of detail: every voxel the mean of 2^3 voxels of `fine` (a box filter on the
// index lattice: coarse voxel J averages fine voxels 2J .. 2J + 1, and sits at their centre).
Volume coarserLevel(const Volume& fine);

}  // namespace haze
