// OpenVDB loading: grid choice, refusal of what cannot be rendered, dense copy; see volume.h.
#include "volume.h"

#include <openvdb/openvdb.h>
#include <openvdb/points/PointDataGrid.h>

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

// Copies the active values of `grid` (voxels and tiles) into `volume`. NaN and infinite values
// become 0 with a warning (SPEC §1 lets the loader reject or zero them; zeroing keeps real
// files with a stray NaN voxel renderable).
template <typename GridT>
void copyActive(const GridT& grid, const openvdb::CoordBBox& bbox, Volume& volume) {
  const glm::ivec3 dims = volume.dims;
  const openvdb::Coord lo = bbox.min().offsetBy(-1);
  std::uint64_t nonFinite = 0;
  for (auto it = grid.tree().cbeginValueOn(); it; ++it) {
    double value = static_cast<double>(*it);
    if (!std::isfinite(value)) {
      nonFinite += it.getVoxelCount();
      continue;
    }
    float density = static_cast<float>(std::max(0.0, value));
    openvdb::CoordBBox box;
    it.getBoundingBox(box);
    volume.activeVoxels += box.volume();
    if (density == 0) continue;
    volume.maxDensity = std::max(volume.maxDensity, density);
    for (int z = box.min().z(); z <= box.max().z(); ++z)
      for (int y = box.min().y(); y <= box.max().y(); ++y) {
        std::size_t row = (std::size_t(z - lo.z()) * dims.y + (y - lo.y())) * dims.x;
        std::fill_n(volume.density.begin() + row + (box.min().x() - lo.x()), box.dim().x(), density);
      }
  }
  if (nonFinite > 0)
    volume.warnings.push_back("grid '" + volume.gridName + "': " + std::to_string(nonFinite) +
                              " NaN or infinite values were set to 0");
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

Volume loadVolume(const std::filesystem::path& file, const std::string& gridName, std::uint64_t maxBytes) {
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
    refuse(file, "has no grid named '" + gridName + "' (grids: " + (names.empty() ? "none" : names) + ")");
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
  if (chosen->isType<openvdb::points::PointDataGrid>())
    refuse(file, "grid '" + volume.gridName + "' is an OpenVDB point data grid, not a volume");
  if (!isScalarFloat(*chosen))
    refuse(file, "grid '" + volume.gridName + "' holds " + chosen->valueType() + " values, not scalar floats");
  if (chosen->getGridClass() == openvdb::GRID_LEVEL_SET)
    refuse(file, "grid '" + volume.gridName + "' is a level set; only fog volumes (densities) can be rendered");
  const openvdb::math::Transform& transform = chosen->transform();
  if (!transform.isLinear())
    refuse(file, "grid '" + volume.gridName + "' has a " + transform.mapType() +
                     " transform; only linear (affine) transforms are supported");

  openvdb::Mat4d m = transform.baseMap()->getAffineMap()->getMat4();
  // OpenVDB matrices act on row vectors (p' = p * M); glm on column vectors.
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) volume.worldFromIndex[r][c] = m(r, c);
  if (std::abs(glm::determinant(glm::dmat3(volume.worldFromIndex))) < 1e-300)
    refuse(file, "grid '" + volume.gridName + "' has a singular transform");

  auto copy = [&](const auto& grid) {
    using GridT = std::decay_t<decltype(grid)>;
    double background = static_cast<double>(grid.background());
    if (!std::isfinite(background) || background > 0)
      refuse(file, "grid '" + volume.gridName + "' has background " + std::to_string(background) +
                       "; only a zero background (a fog volume) can be rendered");
    openvdb::CoordBBox bbox = grid.evalActiveVoxelBoundingBox();
    if (bbox.empty()) return;
    glm::ivec3 dims(bbox.dim().x() + 2, bbox.dim().y() + 2, bbox.dim().z() + 2);
    std::uint64_t bytes = std::uint64_t(dims.x) * dims.y * dims.z * sizeof(float);
    if (bytes > maxBytes)
      refuse(file,
             "grid '" + volume.gridName + "' needs a dense block of " + std::to_string(dims.x) + "x" +
                 std::to_string(dims.y) + "x" + std::to_string(dims.z) + " voxels (" + std::to_string(bytes >> 20) +
                 " MiB), over the limit of " + std::to_string(maxBytes >> 20) + " MiB",
             ErrorCode::VolumeTooLarge);
    volume.indexMin = glm::ivec3(bbox.min().x() - 1, bbox.min().y() - 1, bbox.min().z() - 1);
    volume.dims = dims;
    volume.density.assign(std::size_t(dims.x) * dims.y * dims.z, 0.0f);
    copyActive<GridT>(grid, bbox, volume);
    if (volume.maxDensity <= 0) {  // nothing but zeros: render as empty
      volume.dims = glm::ivec3(0);
      volume.density.clear();
    }
  };
  if (chosen->isType<openvdb::FloatGrid>())
    copy(*openvdb::gridPtrCast<openvdb::FloatGrid>(chosen));
  else
    copy(*openvdb::gridPtrCast<openvdb::DoubleGrid>(chosen));
  if (volume.empty()) volume.warnings.push_back("grid '" + volume.gridName + "' is empty; renders the background");
  return volume;
}

}  // namespace haze
