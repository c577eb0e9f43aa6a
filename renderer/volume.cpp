// OpenVDB loading: grid choice, refusal of what cannot be rendered, dense copy; see volume.h.
#include "volume.h"

#include <openvdb/openvdb.h>
#include <openvdb/points/PointDataGrid.h>
#include <openvdb/tools/Interpolation.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <mutex>

#include "error.h"

namespace haze {
namespace {

[[noreturn]] void refuse(const std::filesystem::path& file, const std::string& why,
                         ErrorCode code = ErrorCode::InvalidVolume) {
  throw Error(code, file.string(), why);
}

void initializeOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });  // registers point grids too
}

std::string className(const openvdb::GridBase& grid) {
  return openvdb::GridBase::gridClassToString(grid.getGridClass());
}

bool isScalarFloat(const openvdb::GridBase& grid) {
  return grid.isType<openvdb::FloatGrid>() || grid.isType<openvdb::DoubleGrid>();
}

// Copies the active values of `grid` (voxels and tiles) into `out`, a dense block of `dims`
// voxels whose voxel 0 is index coordinate `lo`; returns the largest value. NaN and infinite
// values become 0 with a warning (SPEC §1 lets the loader reject or zero them; zeroing keeps
// real files with a stray NaN voxel renderable). Active voxels are counted into `active`.
template <typename GridT>
float copyActive(const GridT& grid, openvdb::Coord lo, glm::ivec3 dims, std::vector<float>& out,
                 std::uint64_t& active, std::vector<std::string>& warnings) {
  std::uint64_t nonFinite = 0;
  float maxValue = 0;
  for (auto it = grid.tree().cbeginValueOn(); it; ++it) {
    double value = static_cast<double>(*it);
    if (!std::isfinite(value)) {
      nonFinite += it.getVoxelCount();
      continue;
    }
    float v = static_cast<float>(std::max(0.0, value));
    openvdb::CoordBBox box;
    it.getBoundingBox(box);
    active += box.volume();
    if (v == 0) continue;
    maxValue = std::max(maxValue, v);
    for (int z = box.min().z(); z <= box.max().z(); ++z)
      for (int y = box.min().y(); y <= box.max().y(); ++y) {
        std::size_t row = (std::size_t(z - lo.z()) * dims.y + (y - lo.y())) * dims.x;
        std::fill_n(out.begin() + row + (box.min().x() - lo.x()), box.dim().x(), v);
      }
  }
  if (nonFinite > 0)
    warnings.push_back("grid '" + grid.getName() + "': " + std::to_string(nonFinite) +
                       " NaN or infinite values were set to 0");
  return maxValue;
}

// Samples `grid` trilinearly through its own transform at every voxel of the block (voxel 0
// at index `lo` of the transform worldFromIndex); returns the largest value.
template <typename GridT>
float resample(const GridT& grid, const glm::dmat4& worldFromIndex, openvdb::Coord lo, glm::ivec3 dims,
               std::vector<float>& out) {
  auto accessor = grid.getConstAccessor();
  openvdb::tools::GridSampler<decltype(accessor), openvdb::tools::BoxSampler> sampler(accessor, grid.transform());
  float maxValue = 0;
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x) {
        glm::dvec3 world(worldFromIndex * glm::dvec4(lo.x() + x, lo.y() + y, lo.z() + z, 1.0));
        double value = static_cast<double>(sampler.wsSample(openvdb::Vec3d(world.x, world.y, world.z)));
        float v = std::isfinite(value) ? static_cast<float>(std::max(0.0, value)) : 0.0f;
        out[(std::size_t(z) * dims.y + y) * dims.x + x] = v;
        maxValue = std::max(maxValue, v);
      }
  return maxValue;
}

glm::dmat4 worldFromIndexOf(const openvdb::GridBase& grid) {
  openvdb::Mat4d m = grid.transform().baseMap()->getAffineMap()->getMat4();
  glm::dmat4 out(1.0);
  // OpenVDB matrices act on row vectors (p' = p * M); glm on column vectors.
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out[r][c] = m(r, c);
  return out;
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

// The active box of a scalar float grid (empty when it has no active values).
openvdb::CoordBBox activeBox(const openvdb::GridBase& grid) {
  return grid.isType<openvdb::FloatGrid>() ? static_cast<const openvdb::FloatGrid&>(grid).evalActiveVoxelBoundingBox()
                                           : static_cast<const openvdb::DoubleGrid&>(grid).evalActiveVoxelBoundingBox();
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
    volume.grids.push_back({grid->getName(), grid->valueType(), className(*grid), grid->activeVoxelCount()});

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
    checkFogGrid(file, *emitting);
    volume.emissionGrid = emitting->getName();
  }

  // The block: the union of both grids' active boxes in the density's index space (the
  // emission box's corners carried through both transforms), plus one voxel of background.
  openvdb::CoordBBox bbox = activeBox(*chosen);
  glm::dmat4 emissionToDensity(1.0);
  bool sameLattice = true;
  if (emitting) {
    glm::dmat4 emissionWorld = worldFromIndexOf(*emitting);
    emissionToDensity = glm::inverse(volume.worldFromIndex) * emissionWorld;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) sameLattice = sameLattice && std::abs(emissionToDensity[c][r] - glm::dmat4(1.0)[c][r]) < 1e-9;
    openvdb::CoordBBox box = activeBox(*emitting);
    if (!box.empty())
      for (int i = 0; i < 8; ++i) {
        glm::dvec3 corner((i & 1) ? box.max().x() + 1 : box.min().x() - 1, (i & 2) ? box.max().y() + 1 : box.min().y() - 1,
                          (i & 4) ? box.max().z() + 1 : box.min().z() - 1);
        glm::dvec3 q(emissionToDensity * glm::dvec4(corner, 1.0));
        bbox.expand(openvdb::Coord(int(std::floor(q.x)), int(std::floor(q.y)), int(std::floor(q.z))));
        bbox.expand(openvdb::Coord(int(std::ceil(q.x)), int(std::ceil(q.y)), int(std::ceil(q.z))));
      }
  }
  if (!bbox.empty()) {
    glm::ivec3 dims(bbox.dim().x() + 2, bbox.dim().y() + 2, bbox.dim().z() + 2);
    std::uint64_t bytes = std::uint64_t(dims.x) * dims.y * dims.z * sizeof(float) * (emitting ? 2 : 1);
    if (bytes > maxBytes)
      refuse(file,
             "grid '" + volume.gridName + "' needs a dense block of " + std::to_string(dims.x) + "x" +
                 std::to_string(dims.y) + "x" + std::to_string(dims.z) + " voxels (" + std::to_string(bytes >> 20) +
                 " MiB), over the limit of " + std::to_string(maxBytes >> 20) + " MiB",
             ErrorCode::VolumeTooLarge);
    const openvdb::Coord lo = bbox.min().offsetBy(-1);
    volume.indexMin = glm::ivec3(lo.x(), lo.y(), lo.z());
    volume.dims = dims;
    const std::size_t voxels = std::size_t(dims.x) * dims.y * dims.z;
    volume.density.assign(voxels, 0.0f);
    if (chosen->isType<openvdb::FloatGrid>())
      volume.maxDensity = copyActive(*openvdb::gridPtrCast<openvdb::FloatGrid>(chosen), lo, dims, volume.density,
                                     volume.activeVoxels, volume.warnings);
    else
      volume.maxDensity = copyActive(*openvdb::gridPtrCast<openvdb::DoubleGrid>(chosen), lo, dims, volume.density,
                                     volume.activeVoxels, volume.warnings);
    if (emitting) {
      volume.emission.assign(voxels, 0.0f);
      std::uint64_t ignored = 0;
      auto fill = [&](const auto& grid) {
        return sameLattice ? copyActive(grid, lo, dims, volume.emission, ignored, volume.warnings)
                           : resample(grid, volume.worldFromIndex, lo, dims, volume.emission);
      };
      volume.maxEmission = emitting->isType<openvdb::FloatGrid>() ? fill(*openvdb::gridPtrCast<openvdb::FloatGrid>(emitting))
                                                                  : fill(*openvdb::gridPtrCast<openvdb::DoubleGrid>(emitting));
    }
    if (volume.empty()) {  // nothing but zeros: render as empty
      volume.dims = glm::ivec3(0);
      volume.density.clear();
      volume.emission.clear();
    }
  }
  if (volume.empty()) volume.warnings.push_back("grid '" + volume.gridName + "' is empty; renders the background");
  return volume;
}

}  // namespace haze
