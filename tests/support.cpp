// Test fixtures; see support.h.
#include "support.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>

#include <nlohmann/json.hpp>

#include "half_grid.h"

namespace haze::test {
namespace {

struct Gl {
  EglContext context;
  Renderer renderer;
};

Gl& gl() {
  static std::unique_ptr<Gl> instance = std::make_unique<Gl>();
  return *instance;
}

}  // namespace

const Renderer& renderer() { return gl().renderer; }

const Renderer& withLayout(VolumeLayout layout) {
  renderer();  // the test binary's context first
  static Renderer dense, sparse;
  dense.tuning.layout = VolumeLayout::Dense;
  sparse.tuning.layout = VolumeLayout::Sparse;
  return layout == VolumeLayout::Dense ? dense : sparse;
}
const EglContext& context() { return gl().context; }

std::filesystem::path dataDir() { return HAZE_TEST_DATA_DIR; }

std::string denseCloudTowardTheSun() {
  std::ifstream in(std::filesystem::path(HAZE_BENCH_SCENES_DIR) / "dense_cloud_toward_the_sun.json");
  const nlohmann::json scene = nlohmann::json::parse(in);
  const nlohmann::json kept = {{"camera", scene.at("camera")}, {"lights", scene.at("lights")}, {"medium", scene.at("medium")}};
  const std::string keys = kept.dump();
  return keys.substr(1, keys.size() - 2);
}

std::filesystem::path outputDir() {
  std::filesystem::path dir = std::filesystem::path(HAZE_TEST_OUTPUT_DIR);
  std::filesystem::create_directories(dir);
  return dir;
}
std::filesystem::path tempDir() {
  // Made on first use, removed when the test binary exits.
  struct TempDir {
    std::filesystem::path path;
    TempDir() {
      std::string pattern = (std::filesystem::temp_directory_path() / "haze-test-XXXXXX").string();
      path = mkdtemp(pattern.data());
    }
    ~TempDir() { std::filesystem::remove_all(path); }
  };
  static TempDir dir;
  return dir.path;
}

std::filesystem::path writeVdb(const std::string& fileName, const std::vector<GridSpec>& specs) {
  openvdb::initialize();
  openvdb::GridPtrVec grids;
  for (const GridSpec& spec : specs) {
    auto grid = openvdb::FloatGrid::create(0.0f);
    grid->setName(spec.name);
    grid->setGridClass(spec.levelSet ? openvdb::GRID_LEVEL_SET : openvdb::GRID_FOG_VOLUME);
    openvdb::Mat4d m;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m(r, c) = spec.worldFromIndex[r][c];
    glm::dvec3 scale(spec.worldFromIndex[0][0], spec.worldFromIndex[1][1], spec.worldFromIndex[2][2]);
    bool axisAligned = glm::dmat3(spec.worldFromIndex) == glm::dmat3(glm::dvec3(scale.x, 0, 0),
                                                                      glm::dvec3(0, scale.y, 0), glm::dvec3(0, 0, scale.z));
    if (axisAligned) {  // a scale-translate map: OpenVDB refuses affine maps of tiny determinant
      auto transform = openvdb::math::Transform::createLinearTransform(1.0);
      transform->preScale(openvdb::Vec3d(scale.x, scale.y, scale.z));
      transform->postTranslate(openvdb::Vec3d(spec.worldFromIndex[3][0], spec.worldFromIndex[3][1], spec.worldFromIndex[3][2]));
      grid->setTransform(transform);
    } else {
      grid->setTransform(openvdb::math::Transform::createLinearTransform(m));
    }
    auto accessor = grid->getAccessor();
    if (spec.asTiles) {
      for (int z = spec.min.z; z <= spec.max.z; z += 8)
        for (int y = spec.min.y; y <= spec.max.y; y += 8)
          for (int x = spec.min.x; x <= spec.max.x; x += 8)
            grid->tree().addTile(1, openvdb::Coord(x, y, z), spec.value({x, y, z}), true);
    } else {
      for (int z = spec.min.z; z <= spec.max.z; ++z)
        for (int y = spec.min.y; y <= spec.max.y; ++y)
          for (int x = spec.min.x; x <= spec.max.x; ++x) accessor.setValue({x, y, z}, spec.value({x, y, z}));
    }
    grids.push_back(spec.half ? openvdb::GridBase::Ptr(convertGrid<HalfGrid>(*grid)) : grid);
  }
  std::filesystem::path path = tempDir() / fileName;
  openvdb::io::File(path.string()).write(grids);
  return path;
}

Scene draftScene(int width, int height) {
  Scene scene;
  scene.quality = qualityPreset("draft");
  scene.output.width = width;
  scene.output.height = height;
  return scene;
}

Image renderFile(const std::filesystem::path& file, Scene scene, PassTimes* times) {
  Volume volume = loadVolume(file, scene.grid, kDefaultMaxVolumeBytes, scene.emission ? scene.emission->grid : "");
  GpuVolume gpu = renderer().upload(volume);
  PassTimes local;
  return renderer().renderScene(gpu, scene, times ? *times : local);
}

void saveImages(const std::string& name, const Image& actual, const Image* expected) {
  writeFile(outputDir() / (name + ".png"), encodePng(actual, 0, false));
  if (!expected) return;
  writeFile(outputDir() / (name + "-expected.png"), encodePng(*expected, 0, false));
  Image diff = actual;
  for (std::size_t i = 0; i < diff.rgba.size(); ++i)
    diff.rgba[i] = i % 4 == 3 ? 1.0f : 4.0f * std::abs(actual.rgba[i] - expected->rgba[i]);
  writeFile(outputDir() / (name + "-diff.png"), encodePng(diff, 0, false));
}

bool envFlag(const char* name) {
  const char* value = std::getenv(name);
  return value && std::string(value) == "1";
}

}  // namespace haze::test
