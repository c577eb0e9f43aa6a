// Golden images: small renders of real volumes compared with EXRs in tests/golden/.
// HAZE_UPDATE_GOLDEN=1 rewrites them (look at the PNGs in test-output/ before committing).
// On failure the actual, expected and diff images land in test-output/.
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "support.h"

namespace haze::test {
namespace {

struct GoldenCase {
  const char* name;
  const char* scene;  // scene JSON; "volume" is a file in tests/data
};

std::ostream& operator<<(std::ostream& out, const GoldenCase& c) { return out << c.name; }

class Golden : public testing::TestWithParam<GoldenCase> {};

// Tolerances: llvmpipe and GPUs differ in texture-filter precision (GPUs keep 8 fractional
// bits of the trilinear weights) and in transcendental functions; 2% relative RMSE and 0.05
// absolute per channel leave room for that and catch any change of the model.
constexpr double kRelativeRmse = 0.02;
constexpr double kMaxAbs = 0.05;

TEST_P(Golden, MatchesTheStoredImage) {
  const GoldenCase c = GetParam();
  Scene scene = parseSceneText(c.scene);
  Image image = renderFile(dataDir() / scene.volume, scene);
  ASSERT_EQ(invalidPixels(image), 0);
  std::filesystem::path golden = std::filesystem::path(HAZE_TEST_GOLDEN_DIR) / (std::string(c.name) + ".exr");
  if (envFlag("HAZE_UPDATE_GOLDEN")) {
    writeFile(golden, encodeExr(image, true));
    saveImages(std::string("golden-") + c.name, image);
    GTEST_SKIP() << "rewrote " << golden;
  }
  ASSERT_TRUE(std::filesystem::exists(golden)) << golden << " is missing; run with HAZE_UPDATE_GOLDEN=1";
  Image expected = decodeExr(golden);
  ASSERT_EQ(expected.width, image.width);
  ASSERT_EQ(expected.height, image.height);
  double error = relativeRmse(image, expected), worst = maxAbsDifference(image, expected);
  EXPECT_LT(error, kRelativeRmse);
  EXPECT_LT(worst, kMaxAbs);
  if (HasFailure()) saveImages(std::string("golden-") + c.name, image, &expected);
}

// An EXR's line offset table (after the header) gives each block of scanlines' byte offset;
// OpenEXR's own reader rebuilds a table left empty, stricter readers refuse the file. So the
// table is read here without OpenEXR: every entry must point at its block, whose first field
// is the block's first scanline.
TEST(Exr, LineOffsetsPointAtTheirBlocks) {
  Image image;
  image.width = 7;
  image.height = 41;  // three blocks of 16 scanlines (ZIP, the default), the last one short
  image.rgba.assign(std::size_t(image.width) * image.height * 4, 0.25f);
  for (bool half : {false, true}) {
    const std::vector<unsigned char> bytes = encodeExr(image, half);
    auto readInt = [&bytes](std::size_t at, int size) {
      std::uint64_t v = 0;
      for (int k = size - 1; k >= 0; --k) v = v << 8 | bytes.at(at + k);
      return v;
    };
    std::size_t at = 8;  // magic and version
    int linesPerBlock = 0;
    while (bytes.at(at) != 0) {  // attributes: name, type (both null-terminated), size, value
      std::string name(reinterpret_cast<const char*>(&bytes[at]));
      at += name.size() + 1;
      at += std::string(reinterpret_cast<const char*>(&bytes[at])).size() + 1;
      std::size_t size = readInt(at, 4);
      at += 4;
      if (name == "compression") linesPerBlock = bytes.at(at) == 3 ? 16 : bytes.at(at) <= 2 ? 1 : 0;
      at += size;
    }
    ++at;
    ASSERT_GT(linesPerBlock, 0) << "a compression this test does not know";
    const int blocks = (image.height + linesPerBlock - 1) / linesPerBlock;
    for (int b = 0; b < blocks; ++b) {
      std::uint64_t offset = readInt(at + 8 * b, 8);
      ASSERT_GT(offset, at + 8 * blocks - 1) << "block " << b << (half ? " (half)" : " (float)");
      EXPECT_EQ(readInt(offset, 4), std::uint64_t(b * linesPerBlock)) << "block " << b;
    }
    const std::filesystem::path file = tempDir() / "exr-offsets.exr";
    writeFile(file, bytes);
    EXPECT_EQ(decodeExr(file).rgba, image.rgba);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Scenes, Golden,
    testing::Values(
        GoldenCase{"smoke_sun_afm", R"({"volume": "ImageEngine_cortex_smoke.vdb",
            "lights": [{"type": "directional", "direction": [-1, -1, -0.5], "intensity": 4}],
            "quality": "draft", "output": {"width": 96, "height": 54}})"},
        GoldenCase{"smoke_sun_dual", R"({"volume": "ImageEngine_cortex_smoke.vdb", "method": "dual",
            "lights": [{"type": "directional", "direction": [-1, -1, -0.5], "intensity": 4}],
            "quality": "draft", "output": {"width": 96, "height": 54}})"},
        GoldenCase{"fire_point_spot", R"({"volume": "PixarAnimationStudios_OpenUSD_densityAndHeat.vdb",
            "medium": {"density_scale": 2, "albedo": [0.9, 0.6, 0.3], "anisotropy": 0.5},
            "lights": [{"type": "point", "position": [10, 10, 0], "intensity": 300},
                       {"type": "spot", "position": [0, 25, -5], "direction": [0, -1, 0], "inner_deg": 10,
                        "outer_deg": 20, "color": [0.3, 0.5, 1], "intensity": 800}],
            "quality": "draft", "output": {"width": 64, "height": 64}})"},
        GoldenCase{"torus_solids", R"({"volume": "Autodesk_arnold-usd_torus01.vdb",
            "camera": {"position": [-6, 8, 20], "look_at": [-6, 0, 5], "fov_y_deg": 50},
            "medium": {"density_scale": 0.2},
            "lights": [{"type": "directional", "direction": [0.3, -1, -0.2], "intensity": 3}],
            "solids": [{"type": "plane", "point": [0, -2, 0], "normal": [0, 1, 0]},
                       {"type": "sphere", "center": [-1, 0, 8], "radius": 1.5, "albedo": [0.8, 0.2, 0.2]}],
            "background": [0.1, 0.1, 0.15], "quality": "draft", "output": {"width": 96, "height": 54}})"},
        GoldenCase{"cloud_transparent", R"({"volume": "TakebeUmi_py_stormscape_for_submission_output_cube_fluid_40_frame_0121.vdb",
            "medium": {"density_scale": 20}, "background": [1, 0, 0],
            "quality": "draft", "output": {"width": 64, "height": 64, "transparent": true}})"}));

}  // namespace
}  // namespace haze::test
