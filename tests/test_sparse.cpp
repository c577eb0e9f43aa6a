// The sparse volume layout (a brick atlas under the block table) renders what the dense layout
// renders; memory grows with the occupied bricks, not the box; far-apart voxels render.
#include <openvdb/openvdb.h>

#include <glm/gtc/matrix_transform.hpp>

#include "error.h"
#include "support.h"

namespace haze::test {
namespace {

const Renderer& withLayout(VolumeLayout layout) {
  renderer();  // the test binary's context first
  static Renderer dense, sparse;
  dense.tuning.layout = VolumeLayout::Dense;
  sparse.tuning.layout = VolumeLayout::Sparse;
  return layout == VolumeLayout::Dense ? dense : sparse;
}

// A fog grid of unit-density voxels at the given index coordinates, written with OpenVDB.
std::filesystem::path scatteredVoxels(const std::string& name, const std::vector<openvdb::Coord>& voxels) {
  openvdb::initialize();
  auto grid = openvdb::FloatGrid::create(0.0f);
  grid->setName("density");
  grid->setGridClass(openvdb::GRID_FOG_VOLUME);
  auto accessor = grid->getAccessor();
  for (const auto& v : voxels) accessor.setValue(v, 1.0f);
  const auto file = tempDir() / name;
  openvdb::io::File(file.string()).write({grid});
  return file;
}

struct LayoutCase {
  const char* file;
  const char* emission;  // emission grid, or ""
  LightType light;
  Method method;
};

class SparseAgainstDense : public ::testing::TestWithParam<LayoutCase> {};

// The same scene in both layouts: the atlas bricks carry the same voxels, so the images agree
// to float rounding in the texture coordinates.
TEST_P(SparseAgainstDense, RendersTheSameImage) {
  const LayoutCase& c = GetParam();
  Volume volume = loadVolume(dataDir() / c.file, "", kDefaultMaxVolumeBytes, c.emission);
  GpuVolume dense = withLayout(VolumeLayout::Dense).upload(volume);
  GpuVolume sparse = withLayout(VolumeLayout::Sparse).upload(volume);
  ASSERT_FALSE(dense.sparse);
  ASSERT_TRUE(sparse.sparse);
  EXPECT_LE(sparse.bricks, std::uint64_t(sparse.blocks.x) * sparse.blocks.y * sparse.blocks.z + 1);
  Scene scene = draftScene(96, 64);
  scene.method = c.method;
  if (c.light == LightType::Point) {
    Light point;
    point.type = LightType::Point;
    auto [lo, hi] = volume.worldBounds();
    point.position = 0.5 * (lo + hi) + glm::dvec3(0, 0.6 * (hi.y - lo.y), 0);
    point.intensity = 4 * glm::dot(hi - lo, hi - lo);
    scene.lights = {point};
  }
  if (*c.emission) {
    scene.emission = Emission{};
    scene.emission->grid = c.emission;
  }
  PassTimes times;
  Image a = withLayout(VolumeLayout::Dense).renderScene(dense, scene, times);
  Image b = withLayout(VolumeLayout::Sparse).renderScene(sparse, scene, times);
  const double difference = relativeRmse(b, a);
  EXPECT_LT(difference, 1e-4) << c.file;
  if (HasFailure()) saveImages(std::string("sparse-") + c.file, b, &a);
}

INSTANTIATE_TEST_SUITE_P(
    BundledVolumes, SparseAgainstDense,
    ::testing::Values(LayoutCase{"ImageEngine_cortex_smoke.vdb", "", LightType::Directional, Method::Afm},
                      LayoutCase{"ImageEngine_cortex_smoke.vdb", "", LightType::Point, Method::Dual},
                      LayoutCase{"Autodesk_arnold-usd_torus01.vdb", "", LightType::Directional, Method::Dual},
                      LayoutCase{"PixarAnimationStudios_OpenUSD_densityAndHeat.vdb", "heat", LightType::Point, Method::Afm},
                      LayoutCase{"Housz_HSim_writer.vdb", "", LightType::Directional, Method::Afm}),
    [](const auto& info) { return "case" + std::to_string(info.index); });

// Two voxels 200000 voxels apart on x: a dense copy would be 800 KB a voxel row of the box
// times its cross-section; the bricks hold two voxels' bricks. A camera at each voxel sees it.
TEST(Sparse, FarApartVoxelsRenderWhereTheCameraSeesThem) {
  const auto file = scatteredVoxels("far-apart.vdb", {openvdb::Coord(0, 0, 0), openvdb::Coord(200000, 0, 0)});
  Volume volume = loadVolume(file);
  EXPECT_EQ(volume.dims, glm::ivec3(200003, 3, 3));
  EXPECT_EQ(volume.density.brickCount(), 2u);
  EXPECT_LT(volume.bytes(), 1u << 20);
  GpuVolume gpu = renderer().upload(volume);
  EXPECT_TRUE(gpu.sparse) << "the dense box exceeds the 3D texture size";
  EXPECT_LT(gpu.bytes, 1u << 20);
  for (double x : {0.0, 200000.0}) {
    Scene scene = draftScene(33, 33);
    scene.densityScale = 4;
    Camera camera;
    camera.position = {x, 0, 6};
    camera.forward = {0, 0, -1};
    camera.fovYDeg = 30;
    scene.camera = camera;
    scene.quality.viewSteps = 64;
    PassTimes times;
    Image image = renderer().renderScene(gpu, scene, times);
    const float centre = image.rgba[(16 * 33 + 16) * 4];
    const float corner = image.rgba[0];
    EXPECT_GT(centre, 0.01f) << "the voxel at x = " << x << " is lit and seen";
    EXPECT_EQ(corner, 0.0f);
    if (HasFailure()) saveImages("far-apart-" + std::to_string(int(x)), image);
  }
}

// Far apart on every axis, the brick index itself would outgrow memory: refused, naming it.
TEST(Sparse, ABoxWhoseBrickIndexOutgrowsTheLimitIsRefused) {
  const auto file = scatteredVoxels("far-diagonal.vdb", {openvdb::Coord(0), openvdb::Coord(200000)});
  try {
    loadVolume(file);
    ADD_FAILURE() << "expected a refusal";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::VolumeTooLarge);
    EXPECT_NE(std::string(e.what()).find("the index of its 8^3 bricks alone needs"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace haze::test
