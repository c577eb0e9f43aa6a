// haze-inspect FILE: reads a .vdb file as a render would and prints one JSON line,
// {"description": ...} (exit 0) or {"error": {"code", "message"}} (exit 1). haze-server runs
// it with resource limits for every file it has not read before (server/inspect.h).
#include <filesystem>
#include <iostream>
#include <new>

#include <nlohmann/json.hpp>

#include "error.h"
#include "volume.h"

namespace {

// What the API says about a volume file: its grids, the chosen grid's world bounds and voxels,
// the grids that can serve as emission. Reads the whole file.
nlohmann::json describeVolume(const std::filesystem::path& file) {
  using namespace haze;
  Volume volume = loadVolume(file);
  nlohmann::json grids = nlohmann::json::array();
  nlohmann::json emissionGrids = nlohmann::json::array();  // what `emission.grid` may name
  for (const GridInfo& g : volume.grids) {
    grids.push_back({{"name", g.name}, {"type", g.type}, {"class", g.gridClass}, {"active_voxels", g.activeVoxels}});
    if (g.scalar && g.gridClass != "level set") emissionGrids.push_back(g.name);
  }
  nlohmann::json bounds = nullptr;
  if (!volume.empty()) {
    auto [lo, hi] = volume.worldBounds();
    bounds = {{"min", {lo.x, lo.y, lo.z}}, {"max", {hi.x, hi.y, hi.z}}};
  }
  return {{"grid", volume.gridName},
          {"grids", grids},
          {"emission_grids", emissionGrids},
          {"world_bounds", bounds},
          {"dims", {volume.dims.x, volume.dims.y, volume.dims.z}},
          {"active_voxels", volume.activeVoxels},
          {"warnings", volume.warnings}};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: haze-inspect FILE.vdb\n";
    return 2;
  }
  using nlohmann::json;
  auto fail = [](const std::string& code, const std::string& message) {
    std::cout << json{{"error", {{"code", code}, {"message", message}}}}.dump() << "\n";
    return 1;
  };
  try {
    std::cout << json{{"description", describeVolume(argv[1])}}.dump() << "\n";
    return 0;
  } catch (const haze::Error& e) {
    // Without the loader's subject (the file): the caller knows which file it asked about.
    return fail(haze::errorCodeName(e.code()), e.message());
  } catch (const std::bad_alloc&) {
    return fail("volume_too_large", "reading the file needs more memory than a volume upload may use");
  } catch (const std::exception& e) {
    return fail("invalid_volume", std::string("the file could not be read (") + e.what() + ")");
  }
}
