// Loader: grid choice, bounds and transforms of the bundled real files (values from
// tests/data/MANIFEST.md), refusals with the file and the reason, and procedural edge cases.
#include <openvdb/openvdb.h>

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

#include "error.h"
#include "support.h"

namespace haze::test {
namespace {

// The error message loading `file` gives; empty if it loads.
std::string refusal(const std::filesystem::path& file, const std::string& grid = "",
                    std::uint64_t maxBytes = kDefaultMaxVolumeBytes) {
  try {
    loadVolume(file, grid, maxBytes);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << "the message names the file";
    return e.what();
  }
  return "";
}

glm::ivec3 indexMax(const Volume& v) { return v.indexMin + v.dims - 2; }
glm::ivec3 indexMinActive(const Volume& v) { return v.indexMin + 1; }
double voxelSize(const Volume& v, int axis) { return glm::length(glm::dvec3(v.worldFromIndex[axis])); }

TEST(Loader, DenseHoudiniSmoke) {
  Volume v = loadVolume(dataDir() / "ImageEngine_cortex_smoke.vdb");
  EXPECT_EQ(v.gridName, "density");
  EXPECT_EQ(indexMinActive(v), glm::ivec3(1, 2, 1));
  EXPECT_EQ(indexMax(v), glm::ivec3(111, 223, 112));
  EXPECT_EQ(v.activeVoxels, 1049275u);
  EXPECT_NEAR(voxelSize(v, 0), 0.476, 5e-4);
  EXPECT_NEAR(v.maxDensity, 5.71484, 1e-3);
}

TEST(Loader, UnnamedThinCloudFallsBackToTheFirstFloatGrid) {
  Volume v = loadVolume(dataDir() / "TakebeUmi_py_stormscape_for_submission_output_cube_fluid_40_frame_0121.vdb");
  EXPECT_EQ(v.gridName, "");
  EXPECT_EQ(indexMinActive(v), glm::ivec3(1, 1, 1));
  EXPECT_EQ(indexMax(v), glm::ivec3(38, 38, 58));
  EXPECT_NEAR(v.maxDensity, 0.0696614, 1e-5);
}

TEST(Loader, BifrostDensityUnderAnotherName) {
  Volume v = loadVolume(dataDir() / "Autodesk_arnold-usd_torus01.vdb");
  EXPECT_EQ(v.gridName, "voxel_fog_density");
  EXPECT_EQ(indexMinActive(v), glm::ivec3(-25, -4, 1));
  EXPECT_EQ(indexMax(v), glm::ivec3(-4, 4, 22));
  EXPECT_NEAR(voxelSize(v, 0), 0.403, 5e-4);
  EXPECT_NEAR(v.maxDensity, 100, 1e-3);
}

TEST(Loader, NonUniformVoxelsAndTranslation) {
  Volume v = loadVolume(dataDir() / "PixarAnimationStudios_OpenUSD_densityAndHeat.vdb");
  EXPECT_EQ(v.gridName, "density");
  EXPECT_EQ(indexMinActive(v), glm::ivec3(1, 1, 31));
  EXPECT_EQ(indexMax(v), glm::ivec3(23, 23, 72));
  EXPECT_NEAR(voxelSize(v, 0), 0.703, 5e-4);
  EXPECT_NEAR(voxelSize(v, 2), 0.716, 5e-4);
  EXPECT_NEAR(v.worldFromIndex[3][0], -8.44, 5e-3);
  EXPECT_NEAR(v.worldFromIndex[3][2], -24.1, 5e-2);
  // The named heat grid is chosen when asked for.
  EXPECT_EQ(loadVolume(dataDir() / "PixarAnimationStudios_OpenUSD_densityAndHeat.vdb", "heat").gridName, "heat");
}

TEST(Loader, ActiveTilesCountAsVoxels) {
  Volume v = loadVolume(dataDir() / "Housz_HSim_writer.vdb");
  EXPECT_EQ(v.gridName, "temperature");
  EXPECT_EQ(v.activeVoxels, 1000000u);
  EXPECT_EQ(indexMinActive(v), glm::ivec3(-50));
  EXPECT_EQ(indexMax(v), glm::ivec3(49));
  const std::vector<float> voxels = v.density.dense();
  std::size_t ones = std::count(voxels.begin(), voxels.end(), 1.0f);
  EXPECT_EQ(ones, 1000000u) << "every voxel of the constant block, tiles included";
}

TEST(Loader, DuplicateNamesPickTheFirstGrid) {
  Volume v = loadVolume(dataDir() / "Autodesk_arnold-usd_grids.vdb");
  EXPECT_EQ(v.grids.size(), 3u);
  EXPECT_EQ(v.activeVoxels, 491u);
  EXPECT_EQ(indexMinActive(v), glm::ivec3(-5));
  EXPECT_NEAR(voxelSize(v, 0), 0.1, 1e-6);
}

TEST(Loader, EmptyGridsLoadAsEmptyWithAWarning) {
  for (const char* file : {"Housz_HSim_test.vdb", "PixarAnimationStudios_OpenUSD_smoke_000001.vdb"}) {
    Volume v = loadVolume(dataDir() / file);
    EXPECT_TRUE(v.empty()) << file;
    EXPECT_EQ(v.gridName, "density");
    ASSERT_EQ(v.warnings.size(), 1u);
    EXPECT_NE(v.warnings[0].find("empty"), std::string::npos);
  }
}

TEST(Loader, RefusesWhatIsNotAFogVolume) {
  EXPECT_NE(refusal(dataDir() / "elliotchance_vsql_test.vdb").find("not a readable OpenVDB file"), std::string::npos);
  EXPECT_NE(refusal(dataDir() / "ImageEngine_cortex_points.vdb").find("point data grid"), std::string::npos);
  EXPECT_NE(refusal(dataDir() / "ImageEngine_cortex_sphere.vdb").find("level set"), std::string::npos);
  EXPECT_NE(refusal(dataDir() / "AcademySoftwareFoundation_openvdb_batch.nvdb").find("NanoVDB"), std::string::npos);
  EXPECT_NE(refusal(dataDir() / "no-such-file.vdb").find("cannot open"), std::string::npos);
  std::string missing = refusal(dataDir() / "ImageEngine_cortex_smoke.vdb", "smoke");
  EXPECT_NE(missing.find("no grid named 'smoke' (grids: 'density')"), std::string::npos) << missing;
}

TEST(Loader, RefusesVolumesOverTheMemoryLimit) {
  // The smoke's bricks take 8.6 MiB (its dense box would take 11 MiB).
  std::string message = refusal(dataDir() / "ImageEngine_cortex_smoke.vdb", "", 4u << 20);
  EXPECT_NE(message.find("grid 'density' needs more than 4 MiB of bricks"), std::string::npos) << message;
  EXPECT_GT(loadVolume(dataDir() / "ImageEngine_cortex_smoke.vdb").bytes(), 4u << 20);
}

TEST(Loader, TilesRenderLikeTheSameVoxels) {
  GridSpec spec;
  spec.min = glm::ivec3(0);
  spec.max = glm::ivec3(15);
  spec.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(0.1));
  spec.value = [](glm::ivec3) { return 2.0f; };
  auto voxels = writeVdb("voxels.vdb", {spec});
  spec.asTiles = true;
  auto tiles = writeVdb("tiles.vdb", {spec});
  Volume a = loadVolume(voxels), b = loadVolume(tiles);
  EXPECT_EQ(a.dims, b.dims);
  EXPECT_EQ(a.density.dense(), b.density.dense());
  Scene scene;
  scene.output.width = 32;
  scene.output.height = 32;
  EXPECT_EQ(renderFile(voxels, scene).rgba, renderFile(tiles, scene).rgba);
}

TEST(Loader, NegativeValuesAndNaNCountAsZero) {
  GridSpec spec;
  spec.max = glm::ivec3(3);
  spec.value = [](glm::ivec3 i) { return i.x < 2 ? -1.0f : 0.5f; };
  Volume v = loadVolume(writeVdb("negative.vdb", {spec}));
  const std::vector<float> voxels = v.density.dense();
  EXPECT_EQ(*std::min_element(voxels.begin(), voxels.end()), 0.0f);
  EXPECT_EQ(v.maxDensity, 0.5f);
  spec.value = [](glm::ivec3 i) { return i.x == 1 ? NAN : i.x == 2 ? INFINITY : 1.0f; };
  Volume nan = loadVolume(writeVdb("nan.vdb", {spec}));
  ASSERT_EQ(nan.warnings.size(), 1u);
  EXPECT_EQ(nan.warnings[0], "grid 'density': 32 NaN or infinite values were set to 0");
  EXPECT_EQ(nan.activeVoxels, 64u) << "zeroed voxels stay the file's active voxels";
  EXPECT_EQ(nan.maxDensity, 1.0f);
  const std::vector<float> nanVoxels = nan.density.dense();
  EXPECT_EQ(std::count_if(nanVoxels.begin(), nanVoxels.end(), [](float d) { return !std::isfinite(d); }), 0);
}

// A real file with negative values and one NaN voxel (a scientific-visualisation block): each
// voxel loads as OpenVDB reads it with negative values as 0, the NaN as 0 with a warning.
TEST(Loader, ARealBlockWithNegativeValuesAndANaN) {
  const auto file = dataDir() / "tomhepz_scivis-openvdb-blender_grid0.vdb";
  Volume v = loadVolume(file);
  EXPECT_EQ(v.gridName, "posdensity");
  EXPECT_EQ(v.activeVoxels, 531441u) << "the NaN voxel is active in the file, so it counts";
  ASSERT_EQ(v.grids.size(), 1u);
  EXPECT_EQ(v.grids[0].activeVoxels, v.activeVoxels);
  EXPECT_EQ(indexMinActive(v), glm::ivec3(-40));
  EXPECT_EQ(indexMax(v), glm::ivec3(40));
  ASSERT_EQ(v.warnings.size(), 1u);
  EXPECT_EQ(v.warnings[0], "grid 'posdensity': 1 NaN or infinite values were set to 0");
  openvdb::io::File vdb(file.string());
  vdb.open();
  const auto grid = openvdb::gridPtrCast<openvdb::FloatGrid>(vdb.readGrid("posdensity"));
  vdb.close();
  std::size_t negative = 0, mismatched = 0;
  float largest = 0;
  for (auto it = grid->cbeginValueOn(); it; ++it) {
    const float value = *it;
    const float expected = std::isfinite(value) ? std::max(value, 0.0f) : 0.0f;
    const glm::ivec3 u = glm::ivec3(it.getCoord().x(), it.getCoord().y(), it.getCoord().z()) - v.indexMin;
    negative += value < 0;
    largest = std::max(largest, expected);
    mismatched += v.density.at(u) != expected;
  }
  EXPECT_GT(negative, 1000u) << "the file holds negative values";
  EXPECT_EQ(mismatched, 0u);
  EXPECT_EQ(v.maxDensity, largest);
}

// SPEC §1's half grids: OpenVDB 11's HalfGrid (type "Tree_half_5_4_3") reads as the same values
// in float, chosen like any scalar grid, and renders as the float grid does.
TEST(Loader, HalfGridsReadAsTheirFloatValues) {
  GridSpec spec;
  spec.name = "smoke";  // no grid named density: the first scalar grid is taken
  spec.max = glm::ivec3(11, 7, 5);
  spec.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(0.1, 0.15, 0.2));
  spec.value = [](glm::ivec3 i) { return float(i.x * 3 + i.y - i.z * 2) / 16.0f; };  // exact in half, some negative
  const auto floats = writeVdb("float.vdb", {spec});
  spec.half = true;
  const auto halves = writeVdb("half.vdb", {spec});
  Volume a = loadVolume(floats), b = loadVolume(halves);
  ASSERT_EQ(b.grids.size(), 1u);
  EXPECT_EQ(b.grids[0].type, "half");
  EXPECT_TRUE(b.grids[0].scalar);
  EXPECT_EQ(b.gridName, "smoke");
  EXPECT_EQ(a.dims, b.dims);
  EXPECT_EQ(a.density.dense(), b.density.dense());
  EXPECT_EQ(b.maxDensity, 40.0f / 16.0f);
  Scene scene;
  scene.output.width = 32;
  scene.output.height = 32;
  EXPECT_EQ(renderFile(floats, scene).rgba, renderFile(halves, scene).rgba);
}

TEST(Loader, RotationAndNonUniformScaleAreHonoured) {
  GridSpec spec;
  spec.max = glm::ivec3(9);
  glm::dmat4 m = glm::translate(glm::dmat4(1.0), glm::dvec3(5, -3, 2));
  m = glm::rotate(m, 0.7, glm::dvec3(0.3, 1, 0.2));
  m = glm::scale(m, glm::dvec3(0.1, 0.2, 0.3));
  spec.worldFromIndex = m;
  Volume v = loadVolume(writeVdb("rotated.vdb", {spec}));
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) EXPECT_NEAR(v.worldFromIndex[c][r], m[c][r], 1e-12);
}

TEST(Loader, RefusesLevelSetsFrustumsAndNonZeroBackgrounds) {
  GridSpec spec;
  spec.max = glm::ivec3(3);
  spec.levelSet = true;
  EXPECT_NE(refusal(writeVdb("ls.vdb", {spec})).find("level set"), std::string::npos);

  openvdb::initialize();
  auto grid = openvdb::FloatGrid::create(0.0f);
  grid->setName("density");
  grid->tree().setValue({0, 0, 0}, 1.0f);
  openvdb::BBoxd box(openvdb::Vec3d(0), openvdb::Vec3d(10));
  grid->setTransform(openvdb::math::Transform::createFrustumTransform(box, 0.5, 2.0, 1.0));
  auto frustum = tempDir() / "frustum.vdb";
  openvdb::io::File(frustum.string()).write({grid});
  EXPECT_NE(refusal(frustum).find("FrustumMap transform; only linear"), std::string::npos) << refusal(frustum);

  auto fogWithBackground = openvdb::FloatGrid::create(0.25f);
  fogWithBackground->setName("density");
  fogWithBackground->tree().setValue({0, 0, 0}, 1.0f);
  auto background = tempDir() / "background.vdb";
  openvdb::io::File(background.string()).write({fogWithBackground});
  EXPECT_NE(refusal(background).find("background 0.25"), std::string::npos) << refusal(background);
}

}  // namespace
}  // namespace haze::test

namespace haze::test {
namespace {

// Emission grids (SPEC §1): the Pixar fire's heat grid on the density's block; the block
// grows to the union of both boxes; another transform is resampled through it; a missing
// name is refused with the file's scalar grids.
TEST(Loader, EmissionGridSharesTheDensityBlock) {
  const auto pixar = dataDir() / "PixarAnimationStudios_OpenUSD_densityAndHeat.vdb";
  Volume plain = loadVolume(pixar);
  Volume fire = loadVolume(pixar, "", kDefaultMaxVolumeBytes, "heat");
  EXPECT_EQ(fire.emissionGrid, "heat");
  EXPECT_EQ(fire.emission.dims(), fire.density.dims());
  EXPECT_GT(fire.maxEmission, 0.0f);
  EXPECT_EQ(plain.emission.brickCount(), 0u);
  EXPECT_FALSE(plain.emits());
  EXPECT_EQ(glm::min(fire.indexMin, plain.indexMin), fire.indexMin);
  EXPECT_EQ(glm::max(fire.indexMin + fire.dims, plain.indexMin + plain.dims), fire.indexMin + fire.dims);

  try {
    loadVolume(pixar, "", kDefaultMaxVolumeBytes, "flame");
    ADD_FAILURE() << "a missing emission grid must be refused";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no grid named 'flame' for emission (scalar grids: 'density', 'heat')"),
              std::string::npos)
        << e.what();
  }

  // Emission where there is no density, in a grid of its own transform (voxels twice as big,
  // shifted): the block reaches over it, and its values arrive trilinearly resampled.
  GridSpec density, glow;
  density.max = glm::ivec3(7);
  glow.name = "glow";
  glow.min = glm::ivec3(8, 0, 0);
  glow.max = glm::ivec3(11, 3, 3);
  glow.value = [](glm::ivec3) { return 5.0f; };
  glow.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(2.0));
  Volume v = loadVolume(writeVdb("glow.vdb", {density, glow}), "", kDefaultMaxVolumeBytes, "glow");
  EXPECT_GE(indexMax(v).x, 23);  // the glow's index 11 is density index 22..23
  EXPECT_NEAR(v.maxEmission, 5.0f, 1e-5);
  const glm::ivec3 inside = glm::ivec3(19, 3, 3) - v.indexMin;  // world (19, 3, 3): glow index (9.5, 1.5, 1.5)
  EXPECT_NEAR(v.emission.at(inside), 5.0f, 1e-5);
}

// An emission grid far finer than the density glows between the density's voxels: sampled at
// their centres alone, most of its hot voxels would vanish, and the empty-space skip would jump
// the blocks they light. The voxels around each hot one stay marked instead.
TEST(Loader, EmissionFarFinerThanTheDensityKeepsItsBlocksMarked) {
  GridSpec density, glints;
  density.max = glm::ivec3(7);
  density.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(0.1));
  glints.name = "glints";
  glints.max = glm::ivec3(159);  // voxels of 0.01, over twice the density's box
  glints.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(0.01));
  auto hot = [](glm::ivec3 i) { return i.x % 23 == 5 && i.y % 19 == 7 && i.z % 17 == 4; };
  glints.value = [hot](glm::ivec3 i) { return hot(i) ? 50.0f : 0.0f; };
  Volume v = loadVolume(writeVdb("glints.vdb", {density, glints}), "", kDefaultMaxVolumeBytes, "glints");
  ASSERT_TRUE(v.emissionLattice);
  int glintsSeen = 0;
  for (int z = 0; z <= 159; ++z)
    for (int y = 0; y <= 159; ++y)
      for (int x = 0; x <= 159; ++x) {
        if (!hot({x, y, z})) continue;
        ++glintsSeen;
        // Its centre in the density's voxels, and the eight around it that a sample there reads.
        const glm::dvec3 q = glm::dvec3(x, y, z) * 0.1 - glm::dvec3(v.indexMin);
        for (int c = 0; c < 8; ++c) {
          const glm::ivec3 corner = glm::ivec3(glm::floor(q)) + glm::ivec3(c & 1, (c >> 1) & 1, c >> 2);
          EXPECT_GT(v.emission.at(corner), 0.0f) << "glint at " << x << ", " << y << ", " << z;
        }
      }
  EXPECT_GT(glintsSeen, 100);
}

}  // namespace
}  // namespace haze::test
