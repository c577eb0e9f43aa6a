// The sparse volume layout (a brick atlas under the block table) renders what the dense layout
// renders; memory grows with the occupied bricks, not the box; far-apart voxels render; levels
// of detail keep the medium's mass and follow the pixel footprint and the memory budget; a
// generated cloud bank too large for a dense copy renders at draft.
#include <sys/resource.h>

#include <openvdb/openvdb.h>

#include <glm/gtc/matrix_transform.hpp>

#include "cloud_bank.h"
#include "error.h"
#include "level_of_detail.h"
#include "support.h"

namespace haze::test {
namespace {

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

double sum(const BrickGrid& grid) {
  double total = 0;
  grid.forEachBrick([&](glm::ivec3, const float* values) {
    for (int i = 0; i < BrickGrid::kBrickValues; ++i) total += values[i];
  });
  return total;
}

// A box filter keeps the medium's mass: each coarse voxel is 8 times the volume of a fine one.
TEST(LevelOfDetail, ACoarserLevelKeepsTheMassAndTheBox) {
  Volume fine = loadVolume(dataDir() / "ImageEngine_cortex_smoke.vdb");
  Volume coarse = coarserLevel(fine);
  EXPECT_EQ(coarse.level, 1);
  EXPECT_NEAR(sum(coarse.density) * 8, sum(fine.density), 1e-5 * sum(fine.density));
  EXPECT_NEAR(coarse.voxelWorld(), 2 * fine.voxelWorld(), 1e-9);
  auto [fineLo, fineHi] = fine.worldBounds();
  auto [coarseLo, coarseHi] = coarse.worldBounds();
  for (int a = 0; a < 3; ++a) {
    EXPECT_LE(coarseLo[a], fineLo[a] + 1e-9);
    EXPECT_GE(coarseHi[a], fineHi[a] - 1e-9);
    EXPECT_LT(fineLo[a] - coarseLo[a], 2 * coarse.voxelWorld());
  }
  EXPECT_LE(coarse.maxDensity, fine.maxDensity);
  EXPECT_LT(coarse.bytes(), fine.bytes() / 3);
}

// The level follows the footprint: twice as far is one level coarser, `final` resolves finer
// than `draft`, no level is coarser than a view step (so a render converges to level 0 as its
// steps grow), a camera inside the box gets level 0, quality.lod wins.
TEST(LevelOfDetail, TheLevelFollowsThePixelFootprint) {
  VolumeShape shape;
  shape.worldMin = glm::dvec3(0);
  shape.worldMax = glm::dvec3(1000);
  shape.voxelWorld = 1;
  Scene scene = draftScene(320, 180);
  Camera camera;
  camera.position = {500, 500, 1000 + 8000};
  camera.forward = {0, 0, -1};
  camera.fovYDeg = 45;
  scene.camera = camera;
  const int far = wantedLevel(shape, scene);
  EXPECT_EQ(far, 4);  // 8000 away: a pixel spans 8000 * 0.0046 = 37 voxels, 2 of level 4's
  scene.camera->position.z = 1000 + 4000;
  EXPECT_EQ(wantedLevel(shape, scene), far - 1);
  Scene final = scene;
  final.quality = qualityPreset("final");
  EXPECT_EQ(wantedLevel(shape, final), far - 3);
  Scene fine = scene;
  fine.quality.viewSteps = 200;  // a step of 8.7 voxels: level 3 at most
  EXPECT_EQ(wantedLevel(shape, fine), 3);
  fine.quality.viewSteps = 2000;
  EXPECT_EQ(wantedLevel(shape, fine), 0);
  scene.camera->position = {500, 500, 500};
  EXPECT_EQ(wantedLevel(shape, scene), 0);
  scene.quality.lod = 5;
  EXPECT_EQ(wantedLevel(shape, scene), 5);
}

// A sun's map reads the level its texels resolve, whatever the camera; a point light's map the
// base level; neither finer than the base.
TEST(LevelOfDetail, AMapReadsTheLevelItsTexelsResolve) {
  VolumeShape shape;
  shape.worldMin = glm::dvec3(0);
  shape.worldMax = glm::dvec3(3300, 300, 3300);
  shape.voxelWorld = 1;
  Scene scene = draftScene(320, 180);  // a 128^2 map: 26 voxels a texel, 2 of level 3's
  Light point;
  point.type = LightType::Point;
  scene.lights.push_back(point);
  EXPECT_EQ(mapLevel(shape, scene, 0, 0), 3);
  EXPECT_EQ(mapLevel(shape, scene, 1, 0), 0);
  EXPECT_EQ(mapLevel(shape, scene, 1, 2), 2);
  Scene moved = scene;
  moved.camera = Camera{};
  moved.camera->position = {1e5, 0, 0};
  EXPECT_EQ(mapLevel(shape, moved, 0, 0), 3);
  Scene fine = scene;
  fine.quality.lightSteps = 4096;  // a light step of 1.1 voxels
  EXPECT_EQ(mapLevel(shape, fine, 0, 0), 0);
  scene.quality = qualityPreset("preview");  // 512^2: 6.4 voxels a texel, under 4 of level 1's
  EXPECT_EQ(mapLevel(shape, scene, 0, 0), 0);
  EXPECT_EQ(mapLevel(shape, scene, 0, 4), 4);
}

// Over the GPU budget, coarser levels are taken until the estimate fits.
TEST(LevelOfDetail, AVolumeOverTheBudgetIsCoarsenedUntilItFits) {
  Volume fine = loadVolume(dataDir() / "ImageEngine_cortex_smoke.vdb");
  const std::uint64_t full = gpuBytesEstimate(fine);
  Volume fitted = coarsenTo(fine, 0, full / 4);
  EXPECT_GE(fitted.level, 1);
  EXPECT_LE(gpuBytesEstimate(fitted), full / 4);
  GpuVolume gpu = renderer().upload(fitted);
  EXPECT_LE(gpu.bytes, full / 4);
  EXPECT_EQ(coarsenTo(fine, 0, full).level, 0);
}

// The image's n x n pixel blocks averaged: a supersampled render brought to size.
Image boxDownsample(const Image& image, int n) {
  Image out;
  out.width = image.width / n;
  out.height = image.height / n;
  out.rgba.assign(std::size_t(out.width) * out.height * 4, 0.0f);
  for (int y = 0; y < out.height * n; ++y)
    for (int x = 0; x < out.width * n; ++x)
      for (int c = 0; c < 4; ++c)
        out.rgba[(std::size_t(y / n) * out.width + x / n) * 4 + c] +=
            image.rgba[(std::size_t(y) * image.width + x) * 4 + c] / float(n * n);
  return out;
}

// Where the footprint rule picks a coarser level, that level renders about as close to the
// pixel-averaged full resolution (a 4 x 4 supersampled render) as the full resolution does
// with one ray a pixel: below a pixel, a coarser level filters what one ray would alias.
TEST(LevelOfDetail, TheChosenLevelIsAsCloseAsTheFullResolution) {
  const Volume full = loadVolume(dataDir() / "ImageEngine_cortex_smoke.vdb");
  const VolumeShape shape = shapeOf(full);
  const Camera framed = frameCamera(shape.worldMin, shape.worldMax);
  const GpuVolume fullGpu = renderer().upload(full);
  Volume level = full;
  for (int l = 1; l <= 2; ++l) {
    level = coarserLevel(level);
    // Back away along the view until the rule picks level l.
    Scene scene = draftScene(160, 90);  // 64 view steps: 4.3 voxels a step allow level 2
    const glm::dvec3 centre = 0.5 * (shape.worldMin + shape.worldMax);
    for (double back = 1; wantedLevel(shape, scene) < l; back *= 1.05) {
      ASSERT_LT(back, 100) << "the rule never picks level " << l;
      Camera camera = framed;
      camera.position = centre + back * (framed.position - centre);
      scene.camera = camera;
    }
    PassTimes times;
    Scene fine = scene;
    fine.output.width *= 4;
    fine.output.height *= 4;
    const Image reference = boxDownsample(renderer().renderScene(fullGpu, fine, times), 4);
    const Image oneRay = renderer().renderScene(fullGpu, scene, times);
    const Image coarse = renderer().renderScene(renderer().upload(level), scene, times, {&fullGpu});
    const double fullError = relativeRmse(oneRay, reference), levelError = relativeRmse(coarse, reference);
    std::printf("level %d at %.0f%% of the framed distance: %.4f; level 0 with one ray a pixel: %.4f\n", l,
                100 * glm::length(scene.camera->position - centre) / glm::length(framed.position - centre), levelError,
                fullError);
    EXPECT_LT(levelError, 1.3 * fullError + 0.01) << "level " << l << " against level 0's " << fullError;
    if (HasFailure()) saveImages("lod-" + std::to_string(l), coarse, &reference);
  }
}

long peakRssMiB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024;
}

// A generated cloud bank over 2048 voxels on two axes with more than 20 million active voxels:
// its dense box would take 2.6 GiB. It loads as bricks, renders at draft through the level
// chosen for the view, and at level 0 in the sparse layout, within bounded memory.
TEST(LargeVolume, AGeneratedCloudBankRendersAtDraft) {
  CloudBankSpec spec;
  spec.size = glm::ivec3(2200, 150, 2200);
  spec.clouds = 420;
  const auto file = tempDir() / "cloud-bank.vdb";
  const CloudBankStats stats = writeCloudBank(file, spec);
  ASSERT_GT(stats.activeVoxels, 20'000'000u);
  ASSERT_GT(stats.boxMax.x - stats.boxMin.x, 2048);
  ASSERT_GT(stats.boxMax.z - stats.boxMin.z, 2048);
  Volume volume = loadVolume(file);
  EXPECT_EQ(volume.activeVoxels, stats.activeVoxels);
  EXPECT_LT(volume.bytes(), 1ull << 30);
  Scene scene = draftScene(160, 90);
  Camera camera;
  camera.position = {-300, 600, -300};
  camera.forward = glm::normalize(glm::dvec3(1400, -550, 1400));
  camera.up = glm::normalize(glm::cross(glm::cross(camera.forward, glm::dvec3(0, 1, 0)), camera.forward));
  scene.camera = camera;
  scene.densityScale = 0.5;
  const int wanted = wantedLevel(shapeOf(volume), scene);
  EXPECT_GE(wanted, 1);
  PassTimes times;
  const Image full = renderer().renderScene(renderer().upload(volume), scene, times);
  const Image chosen =
      renderer().renderScene(renderer().upload(coarsenTo(std::move(volume), wanted, 1ull << 30)), scene, times);
  double meanFull = 0, meanChosen = 0;
  for (std::size_t i = 0; i < full.rgba.size(); i += 4) {
    meanFull += full.rgba[i];
    meanChosen += chosen.rgba[i];
  }
  EXPECT_GT(meanFull, 0);
  EXPECT_NEAR(meanChosen, meanFull, 0.25 * meanFull) << "level " << wanted << " against level 0";
  EXPECT_LT(peakRssMiB(), 3072);
  saveImages("cloud-bank-draft", chosen);
}

}  // namespace
}  // namespace haze::test
