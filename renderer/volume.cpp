// OpenVDB loading: grid choice, refusal of what cannot be rendered, the sparse copy and its
// levels of detail; see volume.h.
#include "volume.h"

#include <openvdb/openvdb.h>
#include <openvdb/points/PointDataGrid.h>
#include <openvdb/tools/Interpolation.h>

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <mutex>

#include "error.h"
#include "half_grid.h"

namespace haze {
namespace {

[[noreturn]] void refuse(const std::filesystem::path& file, const std::string& why,
                         ErrorCode code = ErrorCode::InvalidVolume) {
  throw Error(code, file.string(), why);
}

void initializeOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] {
    openvdb::initialize();  // registers point grids too
    if (!HalfGrid::isRegistered()) HalfGrid::registerGrid();
  });
}

std::string className(const openvdb::GridBase& grid) {
  return openvdb::GridBase::gridClassToString(grid.getGridClass());
}

bool isScalarFloat(const openvdb::GridBase& grid) {
  return grid.isType<openvdb::FloatGrid>() || grid.isType<openvdb::DoubleGrid>() || grid.isType<HalfGrid>();
}

// A half grid as the FloatGrid of the same values (exact: every half is a float); any other
// grid as it is.
openvdb::GridBase::Ptr widened(const openvdb::GridBase::Ptr& grid) {
  if (!grid->isType<HalfGrid>()) return grid;
  return convertGrid<openvdb::FloatGrid>(static_cast<const HalfGrid&>(*grid));
}

glm::dmat4 worldFromIndexOf(const openvdb::GridBase& grid) {
  openvdb::Mat4d m = grid.transform().baseMap()->getAffineMap()->getMat4();
  glm::dmat4 out(1.0);
  // OpenVDB matrices act on row vectors (p' = p * M); glm on column vectors.
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out[r][c] = m(r, c);
  return out;
}

// Refuses a volume whose bricks outgrow `maxBytes` while they are being stored.
void checkBytes(const std::filesystem::path& file, const std::string& gridName, std::uint64_t bytes,
                std::uint64_t maxBytes) {
  if (bytes > maxBytes)
    refuse(file,
           "grid '" + gridName + "' needs more than " + std::to_string(maxBytes >> 20) +
               " MiB of bricks (8^3 voxels each, with their index), over the limit",
           ErrorCode::VolumeTooLarge);
}

// Copies the active values of `grid` (voxels and tiles) into `out`, whose voxel 0 is index
// coordinate `lo`; returns the largest value. NaN and infinite values become 0 with a warning
// (SPEC §1 lets the loader reject or zero them; zeroing keeps real files with a stray NaN voxel
// renderable). Active voxels are counted into `active`, those zeroed too: the count is the
// file's, as vdb_print and the grid's own count report it. `budget` bounds out.bytes() plus
// `otherBytes`.
template <typename GridT>
float copyActive(const std::filesystem::path& file, const GridT& grid, openvdb::Coord lo, BrickGrid& out,
                 std::uint64_t& active, std::vector<std::string>& warnings, std::uint64_t otherBytes,
                 std::uint64_t budget) {
  std::uint64_t nonFinite = 0;
  float maxValue = 0;
  const glm::ivec3 origin(lo.x(), lo.y(), lo.z());
  // Counts `count` voxels of `value` and sets v to what is stored for them; false when there
  // is nothing to store (a zero, or a NaN or infinity, which counts as such).
  auto accept = [&](double value, std::uint64_t count, float& v) {
    active += count;
    if (!std::isfinite(value)) {
      nonFinite += count;
      return false;
    }
    v = static_cast<float>(std::max(0.0, value));
    maxValue = std::max(maxValue, v);
    return v != 0;
  };
  // Room for every brick a leaf overlaps, so the bricks are not moved while they grow.
  std::vector<bool> overlapped(std::size_t(out.bricks().x) * out.bricks().y * out.bricks().z);
  std::size_t bricks = out.brickCount();
  for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
    const openvdb::CoordBBox box = leaf->getNodeBoundingBox();
    const glm::ivec3 first = glm::max(glm::ivec3(box.min().x(), box.min().y(), box.min().z()) - origin, 0) / kBrick;
    const glm::ivec3 last = glm::min(glm::ivec3(box.max().x(), box.max().y(), box.max().z()) - origin, out.dims() - 1) / kBrick;
    for (int z = first.z; z <= last.z; ++z)
      for (int y = first.y; y <= last.y; ++y)
        for (int x = first.x; x <= last.x; ++x) {
          auto mark = overlapped[(std::size_t(z) * out.bricks().y + y) * out.bricks().x + x];
          if (!mark && !out.brick({x, y, z})) ++bricks;
          mark = true;
        }
  }
  out.reserve(bricks);
  for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
    for (auto it = leaf->cbeginValueOn(); it; ++it) {
      const openvdb::Coord c = it.getCoord();
      if (float v; accept(static_cast<double>(*it), 1, v)) out.ref(glm::ivec3(c.x(), c.y(), c.z()) - origin) = v;
    }
    checkBytes(file, grid.getName(), out.bytes() + otherBytes, budget);
  }
  // Active tiles: every voxel they cover.
  auto tiles = grid.tree().cbeginValueOn();
  tiles.setMaxDepth(decltype(tiles)::LEAF_DEPTH - 1);
  for (; tiles; ++tiles) {
    openvdb::CoordBBox box;
    tiles.getBoundingBox(box);
    const glm::ivec3 first = glm::ivec3(box.min().x(), box.min().y(), box.min().z()) - origin;
    const glm::ivec3 last = glm::ivec3(box.max().x(), box.max().y(), box.max().z()) - origin;
    if (float v; accept(static_cast<double>(*tiles), box.volume(), v))
      for (int z = first.z; z <= last.z; ++z)
        for (int y = first.y; y <= last.y; ++y)
          for (int x = first.x; x <= last.x; ++x) out.ref({x, y, z}) = v;
    checkBytes(file, grid.getName(), out.bytes() + otherBytes, budget);
  }
  if (nonFinite > 0)
    warnings.push_back("grid '" + grid.getName() + "': " + std::to_string(nonFinite) +
                       " NaN or infinite values were set to 0");
  return maxValue;
}

// Samples `grid` trilinearly through its own transform at every voxel of `out` (voxel 0 at
// index `lo` of the transform worldFromIndex) that its active values reach; returns the largest
// value. Only the boxes around the grid's leaves and tiles are visited. Within the reach of a
// leaf or tile that holds a positive value, a voxel that samples 0 still gets the smallest
// float: a grid much finer than `out` can glow between out's voxels, and every block the glow
// reaches must stay marked for the empty-space skip.
template <typename GridT>
float resample(const std::filesystem::path& file, const GridT& grid, const glm::dmat4& worldFromIndex,
               openvdb::Coord lo, BrickGrid& out, std::uint64_t otherBytes, std::uint64_t budget) {
  auto accessor = grid.getConstAccessor();
  openvdb::tools::GridSampler<decltype(accessor), openvdb::tools::BoxSampler> sampler(accessor, grid.transform());
  const glm::dmat4 toOut = glm::inverse(worldFromIndex) * worldFromIndexOf(grid);
  float maxValue = 0;
  auto visit = [&](const openvdb::CoordBBox& box, bool glows) {
    glm::dvec3 qLo(INFINITY), qHi(-INFINITY);
    for (int i = 0; i < 8; ++i) {  // the trilinear support: one voxel more on every side
      glm::dvec3 corner((i & 1) ? box.max().x() + 1 : box.min().x() - 1, (i & 2) ? box.max().y() + 1 : box.min().y() - 1,
                        (i & 4) ? box.max().z() + 1 : box.min().z() - 1);
      glm::dvec3 q(toOut * glm::dvec4(corner, 1.0));
      qLo = glm::min(qLo, q);
      qHi = glm::max(qHi, q);
    }
    const glm::ivec3 origin(lo.x(), lo.y(), lo.z());
    glm::ivec3 first = glm::max(glm::ivec3(glm::floor(qLo)) - origin, glm::ivec3(0));
    glm::ivec3 last = glm::min(glm::ivec3(glm::ceil(qHi)) - origin, out.dims() - 1);
    for (int z = first.z; z <= last.z; ++z)
      for (int y = first.y; y <= last.y; ++y)
        for (int x = first.x; x <= last.x; ++x) {
          glm::dvec3 world(worldFromIndex * glm::dvec4(lo.x() + x, lo.y() + y, lo.z() + z, 1.0));
          double value = static_cast<double>(sampler.wsSample(openvdb::Vec3d(world.x, world.y, world.z)));
          float v = std::isfinite(value) ? static_cast<float>(std::max(0.0, value)) : 0.0f;
          if (v == 0 && glows) v = std::numeric_limits<float>::min();
          if (v == 0) continue;
          out.ref({x, y, z}) = v;
          maxValue = std::max(maxValue, v);
        }
    checkBytes(file, grid.getName(), out.bytes() + otherBytes, budget);
  };
  auto positive = [](double value) { return std::isfinite(value) && value > 0; };
  for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
    bool glows = false;
    for (auto it = leaf->cbeginValueOn(); it && !glows; ++it) glows = positive(static_cast<double>(*it));
    visit(leaf->getNodeBoundingBox(), glows);
  }
  for (auto tile = grid.tree().cbeginValueOn(); tile; ++tile)
    if (!tile.isVoxelValue()) {
      openvdb::CoordBBox box;
      tile.getBoundingBox(box);
      visit(box, positive(static_cast<double>(*tile)));
    }
  return maxValue;
}


// Refuses what cannot be rendered as a fog grid: point data, non-scalar values, level sets,
// non-linear or singular transforms, a non-zero background.
void checkFogGrid(const std::filesystem::path& file, const openvdb::GridBase& grid) {
  const std::string name = "grid '" + grid.getName() + "'";
  if (grid.isType<openvdb::points::PointDataGrid>()) refuse(file, name + " is an OpenVDB point data grid, not a volume");
  if (!isScalarFloat(grid)) refuse(file, name + " holds " + grid.valueType() + " values, not scalar floats");
  if (grid.getGridClass() == openvdb::GRID_LEVEL_SET)
    refuse(file, name + " is a level set; only fog volumes (densities) can be rendered");
  if (!grid.transform().isLinear())
    refuse(file, name + " has a " + grid.transform().mapType() + " transform; only linear (affine) transforms are supported");
  if (std::abs(glm::determinant(glm::dmat3(worldFromIndexOf(grid)))) < 1e-300) refuse(file, name + " has a singular transform");
  double background = grid.isType<openvdb::FloatGrid>()
                          ? double(static_cast<const openvdb::FloatGrid&>(grid).background())
                          : static_cast<const openvdb::DoubleGrid&>(grid).background();
  if (!std::isfinite(background) || background > 0)
    refuse(file, name + " has background " + std::to_string(background) +
                     "; only a zero background (a fog volume) can be rendered");
}

// f(grid as the FloatGrid or DoubleGrid it is), for a grid that isScalarFloat accepts and
// `widened` has made no half grid.
template <typename F>
auto withScalarGrid(const openvdb::GridBase::Ptr& grid, F&& f) {
  return grid->isType<openvdb::FloatGrid>() ? f(*openvdb::gridPtrCast<openvdb::FloatGrid>(grid))
                                            : f(*openvdb::gridPtrCast<openvdb::DoubleGrid>(grid));
}

}  // namespace

std::vector<glm::dvec3> Volume::worldCorners() const {
  std::vector<glm::dvec3> corners;
  glm::dvec3 lo(indexMin), hi = glm::dvec3(indexMin + dims - 1);
  for (int i = 0; i < 8; ++i) {
    glm::dvec3 c((i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z);
    corners.push_back(glm::dvec3(worldFromIndex * glm::dvec4(c, 1.0)));
  }
  return corners;
}

std::pair<glm::dvec3, glm::dvec3> Volume::worldBounds() const {
  glm::dvec3 lo(INFINITY), hi(-INFINITY);
  for (const auto& c : worldCorners()) {
    lo = glm::min(lo, c);
    hi = glm::max(hi, c);
  }
  return {lo, hi};
}

BrickGrid::BrickGrid(glm::ivec3 dims)
    : dims_(dims), bricks_((dims + kBrick - 1) / kBrick),
      slots_(std::size_t(bricks_.x) * bricks_.y * bricks_.z, -1) {}

std::uint64_t BrickGrid::indexBytes(glm::ivec3 dims) {
  glm::u64vec3 bricks((glm::u64vec3(dims) + std::uint64_t(kBrick - 1)) / std::uint64_t(kBrick));
  return bricks.x * bricks.y * bricks.z * sizeof(std::int32_t);
}

std::uint64_t BrickGrid::bytes() const {
  return slots_.size() * sizeof(std::int32_t) + values_.size() * sizeof(float);
}

const float* BrickGrid::brick(glm::ivec3 b) const {
  if (glm::any(glm::lessThan(b, glm::ivec3(0))) || glm::any(glm::greaterThanEqual(b, bricks_))) return nullptr;
  std::int32_t slot = slots_[slotOf(b)];
  return slot < 0 ? nullptr : values_.data() + std::size_t(slot) * kBrickValues;
}

float BrickGrid::at(glm::ivec3 voxel) const {
  if (glm::any(glm::lessThan(voxel, glm::ivec3(0))) || glm::any(glm::greaterThanEqual(voxel, dims_))) return 0;
  const float* values = brick(voxel / kBrick);
  if (!values) return 0;
  glm::ivec3 v = voxel % kBrick;
  return values[(v.z * kBrick + v.y) * kBrick + v.x];
}

float& BrickGrid::ref(glm::ivec3 voxel) {
  const glm::ivec3 b = voxel / kBrick;
  if (b != lastBrick_) {
    std::int32_t& slot = slots_[slotOf(b)];
    if (slot < 0) {
      slot = std::int32_t(brickCount());
      values_.resize(values_.size() + kBrickValues, 0.0f);
    }
    lastBrick_ = b;
    lastOffset_ = std::size_t(slot) * kBrickValues;
  }
  const glm::ivec3 v = voxel % kBrick;
  return values_[lastOffset_ + (v.z * kBrick + v.y) * kBrick + v.x];
}

std::vector<float> BrickGrid::dense() const {
  std::vector<float> voxels(std::size_t(dims_.x) * dims_.y * dims_.z, 0.0f);
  forEachBrick([&](glm::ivec3 b, const float* values) {
    for (int z = 0; z < kBrick; ++z)
      for (int y = 0; y < kBrick; ++y)
        for (int x = 0; x < kBrick; ++x) {
          glm::ivec3 v = b * kBrick + glm::ivec3(x, y, z);
          if (glm::all(glm::lessThan(v, dims_)))
            voxels[(std::size_t(v.z) * dims_.y + v.y) * dims_.x + v.x] = values[(z * kBrick + y) * kBrick + x];
        }
  });
  return voxels;
}

double Volume::voxelWorld() const {
  glm::dmat3 m(worldFromIndex);
  return std::max({glm::length(m[0]), glm::length(m[1]), glm::length(m[2])});
}

Volume coarserLevel(const Volume& fine) {
  Volume coarse;
  coarse.file = fine.file;
  coarse.gridName = fine.gridName;
  coarse.grids = fine.grids;
  coarse.level = fine.level + 1;
  coarse.emissionGrid = fine.emissionGrid;
  coarse.activeVoxels = fine.activeVoxels;
  coarse.warnings = fine.warnings;
  // Coarse voxel J sits at fine index 2J + 1/2, the centre of the voxels it averages.
  coarse.worldFromIndex = fine.worldFromIndex * glm::translate(glm::dmat4(1.0), glm::dvec3(0.5)) *
                          glm::scale(glm::dmat4(1.0), glm::dvec3(2.0));
  coarse.frameOrigin = fine.frameOrigin;
  if (fine.empty()) return coarse;
  auto floorHalf = [](glm::ivec3 i) { return glm::ivec3(glm::floor(glm::dvec3(i) / 2.0)); };
  const glm::ivec3 lo = floorHalf(fine.indexMin + 1) - 1, hi = floorHalf(fine.indexMin + fine.dims - 2) + 1;
  coarse.indexMin = lo;
  coarse.dims = hi - lo + 1;
  auto halve = [&](const BrickGrid& from, float& maxValue) {
    BrickGrid to(coarse.dims);
    to.reserve(from.brickCount());
    from.forEachBrick([&](glm::ivec3 b, const float* values) {
      for (int z = 0; z < kBrick; ++z)
        for (int y = 0; y < kBrick; ++y)
          for (int x = 0; x < kBrick; ++x) {
            float v = values[(z * kBrick + y) * kBrick + x];
            if (v != 0) to.ref(floorHalf(fine.indexMin + b * kBrick + glm::ivec3(x, y, z)) - lo) += v / 8.0f;
          }
    });
    maxValue = 0;
    to.forEachBrick([&](glm::ivec3, const float* values) {
      maxValue = std::max(maxValue, *std::max_element(values, values + BrickGrid::kBrickValues));
    });
    return to;
  };
  coarse.density = halve(fine.density, coarse.maxDensity);
  if (!fine.emissionGrid.empty()) coarse.emission = halve(fine.emission, coarse.maxEmission);
  return coarse;
}

Volume loadVolume(const std::filesystem::path& file, const std::string& gridName, std::uint64_t maxBytes,
                  const std::string& emissionGrid) {
  initializeOpenVdb();
  {
    std::ifstream in(file, std::ios::binary);
    if (!in) refuse(file, "cannot open the file", ErrorCode::NotFound);
    char magic[8] = {};
    in.read(magic, sizeof magic);
    // NanoVDB files start with "NanoVDB" (little-endian magic 0x304244566f6e614e).
    if (std::string_view(magic, 7) == "NanoVDB")
      refuse(file, "this is a NanoVDB file; convert it to OpenVDB (.vdb) first, e.g. with nanovdb_convert",
             ErrorCode::NotOpenVdb);
  }

  openvdb::GridPtrVecPtr grids;
  try {
    openvdb::io::File vdb(file.string());
    vdb.open(false);
    grids = vdb.getGrids();
    vdb.close();
  } catch (const std::exception& e) {
    refuse(file, std::string("not a readable OpenVDB file (") + e.what() + ")", ErrorCode::NotOpenVdb);
  }

  Volume volume;
  volume.file = file.string();
  for (const auto& grid : *grids)
    volume.grids.push_back({grid->getName(), grid->valueType(), className(*grid), grid->activeVoxelCount(), isScalarFloat(*grid)});

  // Grid choice: the named grid, else "density", else the first scalar float fog grid.
  openvdb::GridBase::Ptr chosen;
  const std::string wanted = gridName.empty() ? "density" : gridName;
  for (const auto& grid : *grids)
    if (grid->getName() == wanted) { chosen = grid; break; }
  if (!chosen && !gridName.empty()) {
    std::string names;
    for (const auto& g : volume.grids) names += (names.empty() ? "'" : ", '") + g.name + "'";
    // The scene's mistake, not the file's: the field is named, the file is in the message.
    throw Error(ErrorCode::InvalidScene, "grid",
                file.string() + " has no grid named '" + gridName + "' (grids: " + (names.empty() ? "none" : names) + ")");
  }
  if (!chosen)
    for (const auto& grid : *grids)
      if (isScalarFloat(*grid) && grid->getGridClass() != openvdb::GRID_LEVEL_SET) { chosen = grid; break; }
  if (!chosen) {
    for (const auto& grid : *grids) {
      if (grid->isType<openvdb::points::PointDataGrid>())
        refuse(file, "grid '" + grid->getName() + "' is an OpenVDB point data grid, not a volume");
      if (isScalarFloat(*grid) && grid->getGridClass() == openvdb::GRID_LEVEL_SET)
        refuse(file, "grid '" + grid->getName() + "' is a level set; only fog volumes (densities) can be rendered");
    }
    refuse(file, grids->empty() ? "holds no grids" : "has no scalar float grid to render");
  }

  chosen = widened(chosen);
  volume.gridName = chosen->getName();
  checkFogGrid(file, *chosen);
  volume.worldFromIndex = worldFromIndexOf(*chosen);

  // The emission grid: by name only, a fog grid like the density.
  openvdb::GridBase::Ptr emitting;
  if (!emissionGrid.empty()) {
    for (const auto& grid : *grids)
      if (grid->getName() == emissionGrid) { emitting = grid; break; }
    if (!emitting) {
      std::string names;
      for (const auto& grid : *grids)
        if (isScalarFloat(*grid) && grid->getGridClass() != openvdb::GRID_LEVEL_SET)
          names += (names.empty() ? "'" : ", '") + grid->getName() + "'";
      throw Error(ErrorCode::InvalidScene, "emission.grid",
                  file.string() + " has no grid named '" + emissionGrid + "' for emission (scalar grids: " +
                      (names.empty() ? "none" : names) + ")");
    }
    emitting = widened(emitting);
    checkFogGrid(file, *emitting);
    volume.emissionGrid = emitting->getName();
  }

  // The block: the union of both grids' active boxes in the density's index space (the
  // emission box's corners carried through both transforms), plus one voxel of background.
  openvdb::CoordBBox bbox = chosen->evalActiveVoxelBoundingBox();
  const openvdb::CoordBBox emissionBox = emitting ? emitting->evalActiveVoxelBoundingBox() : openvdb::CoordBBox();
  glm::dmat4 emissionToDensity(1.0);
  bool sameLattice = true;
  if (emitting) {
    glm::dmat4 emissionWorld = worldFromIndexOf(*emitting);
    emissionToDensity = glm::inverse(volume.worldFromIndex) * emissionWorld;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) sameLattice = sameLattice && std::abs(emissionToDensity[c][r] - glm::dmat4(1.0)[c][r]) < 1e-9;
    if (!emissionBox.empty())
      for (int i = 0; i < 8; ++i) {
        glm::dvec3 corner((i & 1) ? emissionBox.max().x() + 1 : emissionBox.min().x() - 1,
                          (i & 2) ? emissionBox.max().y() + 1 : emissionBox.min().y() - 1,
                          (i & 4) ? emissionBox.max().z() + 1 : emissionBox.min().z() - 1);
        glm::dvec3 q(emissionToDensity * glm::dvec4(corner, 1.0));
        bbox.expand(openvdb::Coord(int(std::floor(q.x)), int(std::floor(q.y)), int(std::floor(q.z))));
        bbox.expand(openvdb::Coord(int(std::ceil(q.x)), int(std::ceil(q.y)), int(std::ceil(q.z))));
      }
  }
  if (!bbox.empty()) {
    const glm::ivec3 dims(bbox.dim().x() + 2, bbox.dim().y() + 2, bbox.dim().z() + 2);
    const std::uint64_t indexBytes = BrickGrid::indexBytes(dims) * (emitting ? 2 : 1);
    if (indexBytes > maxBytes)
      refuse(file,
             "grid '" + volume.gridName + "' spans " + std::to_string(dims.x) + "x" + std::to_string(dims.y) + "x" +
                 std::to_string(dims.z) + " voxels; the index of its 8^3 bricks alone needs " +
                 std::to_string(indexBytes >> 20) + " MiB, over the limit of " + std::to_string(maxBytes >> 20) + " MiB",
             ErrorCode::VolumeTooLarge);
    const openvdb::Coord lo = bbox.min().offsetBy(-1);
    volume.indexMin = glm::ivec3(lo.x(), lo.y(), lo.z());
    volume.dims = dims;
    volume.density = BrickGrid(dims);
    const std::uint64_t otherIndex = emitting ? BrickGrid::indexBytes(dims) : 0;
    volume.maxDensity = withScalarGrid(chosen, [&](const auto& grid) {
      return copyActive(file, grid, lo, volume.density, volume.activeVoxels, volume.warnings, otherIndex, maxBytes);
    });
    if (emitting) {
      volume.emission = BrickGrid(dims);
      std::uint64_t ignored = 0;
      if (!sameLattice && !emissionBox.empty()) {
        Volume::Lattice& lattice = volume.emissionLattice.emplace();
        const openvdb::Coord ownLo = emissionBox.min().offsetBy(-1);
        lattice.indexMin = glm::ivec3(ownLo.x(), ownLo.y(), ownLo.z());
        lattice.worldFromIndex = worldFromIndexOf(*emitting);
        const openvdb::Coord dimsOwn = emissionBox.dim();
        lattice.values = BrickGrid(glm::ivec3(dimsOwn.x() + 2, dimsOwn.y() + 2, dimsOwn.z() + 2));
        withScalarGrid(emitting, [&](const auto& grid) {
          return copyActive(file, grid, ownLo, lattice.values, ignored, volume.warnings, volume.bytes(), maxBytes);
        });
      }
      const std::uint64_t otherBytes = volume.bytes();
      volume.maxEmission = withScalarGrid(emitting, [&](const auto& grid) {
        return sameLattice ? copyActive(file, grid, lo, volume.emission, ignored, volume.warnings, otherBytes, maxBytes)
                           : resample(file, grid, volume.worldFromIndex, lo, volume.emission, otherBytes, maxBytes);
      });
    }
    auto [worldLo, worldHi] = volume.worldBounds();
    volume.frameOrigin = 0.5 * (worldLo + worldHi);
    if (volume.empty()) {  // nothing but zeros: render as empty
      volume.dims = glm::ivec3(0);
      volume.density = BrickGrid();
      volume.emission = BrickGrid();
      volume.emissionLattice.reset();
    }
  }
  if (volume.empty()) volume.warnings.push_back("grid '" + volume.gridName + "' is empty; renders the background");
  return volume;
}

}  // namespace haze
