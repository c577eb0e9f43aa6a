// Scene JSON: defaults, and refusals that name the field.
#include <cmath>

#include <gtest/gtest.h>

#include "error.h"
#include "renderer.h"
#include "scene.h"

namespace haze {
namespace {

// The field named by the error parsing `text`; empty if it parses.
std::string refusedField(const std::string& text) {
  try {
    parseSceneText(text);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidScene);
    return e.subject();
  }
  return "";
}

TEST(Scene, DefaultsFollowTheSpec) {
  Scene s = parseSceneText(R"({"volume": "a.vdb"})");
  EXPECT_EQ(s.method, Method::Afm);
  EXPECT_EQ(s.quality.preset, "preview");
  EXPECT_EQ(s.output.width, 640);
  EXPECT_EQ(s.output.height, 360);
  EXPECT_EQ(s.output.format, "png");
  EXPECT_FALSE(s.camera.has_value());
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_EQ(s.lights[0].intensity, 3);
  EXPECT_EQ(s.densityScale, 1);
  EXPECT_TRUE(parseSceneText(R"({"volume": "a.vdb", "lights": []})").lights.empty());
}

TEST(Scene, TheSpecExampleParses) {
  Scene s = parseSceneText(R"({
    "volume": "path/to/file.vdb", "grid": "density",
    "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 40},
    "lights": [{"type": "directional", "direction": [-1, -1, -0.5], "color": [1, 1, 1], "intensity": 3}],
    "medium": {"density_scale": 1.0, "albedo": [0.9, 0.9, 0.9], "anisotropy": 0.0},
    "background": [0, 0, 0],
    "solids": [{"type": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "albedo": [0.5, 0.5, 0.5]}],
    "quality": "preview", "method": "afm",
    "output": {"width": 640, "height": 360, "format": "png", "exposure": 0, "transparent": false}})");
  EXPECT_NEAR(s.camera->forward.z, -1, 1e-12);
  EXPECT_NEAR(glm::length(s.lights[0].direction), 1, 1e-12);
  EXPECT_EQ(s.solids.size(), 1u);
}

TEST(Scene, QualityObjectOverridesItsPreset) {
  Scene s = parseSceneText(
      R"({"volume": "a", "quality": {"preset": "draft", "coefficients": 12, "view_steps": 99, "samples_per_lookup": 3}})");
  EXPECT_EQ(s.quality.coefficients, 12);
  EXPECT_EQ(s.quality.viewSteps, 99);
  EXPECT_EQ(s.quality.samplesPerLookup, 3);
  EXPECT_EQ(s.quality.mapSize, qualityPreset("draft").mapSize);
}

// A scene that gives no map_size gets a map whose texels are no coarser than its spacing of
// light lookups (every samples_per_lookup view steps), so more view steps converge, map
// included; within a quarter of the map memory limit, and never smaller than its preset's. A
// given map_size stays as given.
TEST(Scene, MapSizeFollowsTheViewStepsUnlessGiven) {
  auto mapSize = [](const std::string& quality, const std::string& lights = "") {
    return parseSceneText(R"({"volume": "a", )" + lights + R"("quality": )" + quality + "}").quality.mapSize;
  };
  for (const char* preset : {"draft", "preview", "final"})
    EXPECT_EQ(mapSize(std::string(R"({"preset": ")") + preset + R"("})"), qualityPreset(preset).mapSize) << preset;
  EXPECT_EQ(mapSize(R"({"view_steps": 100})"), qualityPreset("preview").mapSize);
  EXPECT_EQ(mapSize(R"({"view_steps": 1000, "samples_per_lookup": 1})"), 1000);
  EXPECT_EQ(mapSize(R"({"view_steps": 2000, "samples_per_lookup": 2})"), 1000);  // one texel a lookup
  EXPECT_EQ(mapSize(R"({"view_steps": 1999, "samples_per_lookup": 2})"), 1000);
  EXPECT_EQ(mapSize(R"({"view_steps": 4096})"), Limits::kMaxMapSize);
  EXPECT_EQ(mapSize(R"({"view_steps": 1000, "map_size": 64})"), 64);
  // Eight point lights, each counted as a cube map: 48 faces of 148 bytes a texel at preview
  // (56 slices, knots, shadow) fit 388 texels a side in a gigabyte, below preview's own 512;
  // of 84 bytes at draft (24 slices), 516.
  std::string points = R"("lights": [)";
  for (int i = 0; i < Limits::kMaxLights; ++i) points += std::string(i ? ", " : "") + R"({"type": "point", "position": [0, 0, 0]})";
  points += "], ";
  EXPECT_EQ(mapSize(R"({"view_steps": 4096})", points), qualityPreset("preview").mapSize);
  EXPECT_EQ(mapSize(R"({"preset": "draft", "view_steps": 4096})", points), 516);
}

// A cube map's faces (a point or spot light inside or around the volume) take the preset's cube
// size, or the lookups where they are more, never more than the map size; a named map_size
// sets every map.
TEST(Scene, CubeMapsTakeThePresetsCubeSizeUnlessGiven) {
  auto quality = [](const std::string& text) { return parseSceneText(R"({"volume": "a", "quality": )" + text + "}").quality; };
  for (const char* preset : {"draft", "preview", "final"}) {
    const Quality q = quality(std::string("\"") + preset + "\"");
    EXPECT_FALSE(q.mapSizeGiven);
    EXPECT_EQ(cubeFaceSize(q), qualityPreset(preset).cubeMapSize) << preset;
    EXPECT_LE(cubeFaceSize(q), q.mapSize) << preset;
  }
  EXPECT_EQ(cubeFaceSize(quality(R"({"preset": "preview", "view_steps": 300})")), 300);  // the lookups
  EXPECT_EQ(cubeFaceSize(quality(R"({"preset": "preview", "view_steps": 600, "samples_per_lookup": 2})")), 300);
  EXPECT_EQ(cubeFaceSize(quality(R"({"preset": "final", "view_steps": 1000})")), 1000);
  const Quality named = quality(R"({"preset": "preview", "map_size": 100})");
  EXPECT_TRUE(named.mapSizeGiven);
  EXPECT_EQ(cubeFaceSize(named), 100);
}

// A slices map whose scene gives no coefficients stores at least one slice for every 8 light
// steps, so more light steps converge along the map's rays; the count skips those where S - 1
// is a multiple of the 7 warp segments, and is never below its preset's (the renderer lowers
// it to fit one render: Lights.SlicesLeftToThePresetFitEightCubeMaps). Given coefficients, and
// other maps, stay as given.
TEST(Scene, SlicesFollowTheLightStepsUnlessGiven) {
  auto slices = [](const std::string& quality, const std::string& lights = "") {
    return parseSceneText(R"({"volume": "a", )" + lights + R"("quality": )" + quality + "}").quality.coefficients;
  };
  for (const char* preset : {"draft", "preview", "final"})
    EXPECT_EQ(slices(std::string(R"({"preset": ")") + preset + R"("})"), qualityPreset(preset).coefficients) << preset;
  EXPECT_EQ(slices(R"({"preset": "draft", "light_steps": 128})"), qualityPreset("draft").coefficients);  // 16 < 24
  EXPECT_EQ(slices(R"({"preset": "draft", "light_steps": 256})"), 32);
  EXPECT_EQ(slices(R"({"preset": "draft", "light_steps": 384})"), 48);
  EXPECT_EQ(slices(R"({"preset": "draft", "light_steps": 512})"), 68);  // 64 - 1 = 63 = 9 x 7
  EXPECT_EQ(slices(R"({"preset": "draft", "light_steps": 1024})"), 128);
  EXPECT_EQ(slices(R"({"preset": "draft", "light_steps": 2048})"), 256);  // past the levels' and DCT's 128
  EXPECT_EQ(slices(R"({"preset": "draft", "light_steps": 4096})"), 508);  // 4096 / 8 = 512, but 511 = 73 x 7 segments
  EXPECT_EQ(slices(R"({"preset": "draft", "light_steps": 1024, "coefficients": 16})"), 16);
  EXPECT_EQ(slices(R"({"preset": "draft", "light_steps": 1024, "map": "levels"})"), qualityPreset("draft").coefficients);
  auto given = [](const std::string& quality) {
    return parseSceneText(R"({"volume": "a", "quality": )" + quality + "}").quality.coefficientsGiven;
  };
  EXPECT_FALSE(given(R"("final")"));
  EXPECT_FALSE(given(R"({"preset": "final", "light_steps": 1024})"));
  EXPECT_TRUE(given(R"({"preset": "final", "coefficients": 60})"));
}

// A scene without "quality" renders at preview: the preset's values, not other defaults.
TEST(Scene, MissingQualityIsThePreviewPresetsValues) {
  for (const Quality& q : {parseSceneText(R"({"volume": "a"})").quality, Scene{}.quality}) {
    const Quality preview = qualityPreset("preview");
    EXPECT_EQ(q.preset, "preview");
    EXPECT_EQ(q.mapSize, preview.mapSize);
    EXPECT_EQ(q.coefficients, preview.coefficients);
    EXPECT_EQ(q.lightSteps, preview.lightSteps);
    EXPECT_EQ(q.viewSteps, preview.viewSteps);
    EXPECT_EQ(q.samplesPerLookup, preview.samplesPerLookup);
    EXPECT_EQ(q.map, MapKind::Slices);
  }
  EXPECT_EQ(qualityPreset("preview").mapSize, 512);
  EXPECT_EQ(qualityPreset("preview").coefficients, 56);
  EXPECT_EQ(qualityPreset("preview").viewSteps, 192);
  EXPECT_EQ(qualityPreset("preview").samplesPerLookup, 1);
}

TEST(Scene, QualityMapChoosesTheRepresentation) {
  EXPECT_EQ(parseSceneText(R"({"volume": "a", "quality": {"map": "dct"}})").quality.map, MapKind::Dct);
  EXPECT_EQ(parseSceneText(R"({"volume": "a", "quality": {"map": "levels"}})").quality.map, MapKind::Levels);
  EXPECT_EQ(parseSceneText(R"({"volume": "a", "quality": {"map": "slices"}})").quality.map, MapKind::Slices);
  EXPECT_EQ(parseSceneText(R"({"volume": "a", "quality": {"preset": "final", "map": "levels"}})").quality.coefficients,
            qualityPreset("final").coefficients);
}

TEST(Scene, EmissionFieldsAndDefaults) {
  Scene none = parseSceneText(R"({"volume": "a"})");
  EXPECT_FALSE(none.emission.has_value());
  Scene s = parseSceneText(R"({"volume": "a", "emission": {"grid": "heat"}})");
  ASSERT_TRUE(s.emission.has_value());
  EXPECT_EQ(s.emission->grid, "heat");
  EXPECT_EQ(s.emission->mode, EmissionMode::Color);
  EXPECT_EQ(s.emission->color, glm::dvec3(1));
  EXPECT_EQ(s.emission->intensity, 1);
  EXPECT_EQ(s.emission->temperatureScale, 1);
  Scene fire = parseSceneText(R"({"volume": "a", "emission": {"grid": "temperature", "mode": "blackbody",
      "intensity": 2, "temperature_scale": 1500}})");
  EXPECT_EQ(fire.emission->mode, EmissionMode::Blackbody);
  EXPECT_EQ(fire.emission->temperatureScale, 1500);
  EXPECT_EQ(refusedField(R"({"volume": "a", "emission": {}})"), "emission.grid");
  EXPECT_EQ(refusedField(R"({"volume": "a", "emission": {"grid": "heat", "mode": "plasma"}})"), "emission.mode");
  EXPECT_EQ(refusedField(R"({"volume": "a", "emission": {"grid": "heat", "intensity": -1}})"), "emission.intensity");
  EXPECT_EQ(refusedField(R"({"volume": "a", "emission": {"grid": "heat", "colour": [1, 1, 1]}})"), "emission.colour");
}

TEST(Scene, CameraMatrixIsCameraToWorldLookingDownMinusZ) {
  // A camera at (1, 2, 3) turned 90 degrees about +Y: it looks down world -X.
  Scene s = parseSceneText(R"({"volume": "a", "camera": {"fov_y_deg": 30,
      "matrix": [0, 0, -1, 0,  0, 1, 0, 0,  1, 0, 0, 0,  1, 2, 3, 1]}})");
  EXPECT_NEAR(s.camera->forward.x, -1, 1e-12);
  EXPECT_NEAR(s.camera->up.y, 1, 1e-12);
  EXPECT_EQ(s.camera->position, glm::dvec3(1, 2, 3));
}

TEST(Scene, RefusalsNameTheField) {
  EXPECT_EQ(refusedField(R"({})"), "volume");
  EXPECT_EQ(refusedField(R"({"volume": "a", "colour": 1})"), "colour");
  EXPECT_EQ(refusedField(R"({"volume": "a", "camera": {"fov_y_deg": 180}})"), "camera.fov_y_deg");
  EXPECT_EQ(refusedField(R"({"volume": "a", "camera": {"fov_y_deg": 0}})"), "camera.fov_y_deg");
  EXPECT_EQ(refusedField(R"({"volume": "a", "camera": {"position": [1, 1, 1], "look_at": [1, 1, 1]}})"), "camera.look_at");
  EXPECT_EQ(refusedField(R"({"volume": "a", "camera": {"up": [0, 0, 1]}})"), "camera.up");
  EXPECT_EQ(refusedField(R"({"volume": "a", "camera": {"position": [0, "1", 0]}})"), "camera.position[1]");
  // A coordinate so large that the view direction overflows is refused as what it is.
  try {
    parseSceneText(R"({"volume": "a", "camera": {"position": [1e308, 0, 0], "look_at": [0, 0, 0]}})");
    ADD_FAILURE() << "a camera at 1e308 was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.subject(), "camera.position[0]");
    EXPECT_NE(std::string(e.what()).find("must be in"), std::string::npos) << e.what();
  }
  EXPECT_EQ(refusedField(R"({"volume": "a", "lights": [{"type": "directional", "direction": [0, 0, 0]}]})"),
            "lights[0].direction");
  EXPECT_EQ(refusedField(R"({"volume": "a", "lights": [{"type": "point"}]})"), "lights[0].position");
  EXPECT_EQ(refusedField(R"({"volume": "a", "lights": [{"type": "laser"}]})"), "lights[0].type");
  EXPECT_EQ(refusedField(R"({"volume": "a", "lights": [{"type": "spot", "position": [0,0,0], "inner_deg": 40, "outer_deg": 30}]})"),
            "lights[0].inner_deg");
  EXPECT_EQ(refusedField(R"({"volume": "a", "medium": {"anisotropy": 1}})"), "medium.anisotropy");
  EXPECT_EQ(refusedField(R"({"volume": "a", "medium": {"albedo": [0.5, 1.5, 0.5]}})"), "medium.albedo[1]");
  EXPECT_EQ(refusedField(R"({"volume": "a", "medium": {"density_scale": -1}})"), "medium.density_scale");
  EXPECT_EQ(refusedField(R"({"volume": "a", "solids": [{"type": "box", "min": [0,0,0], "max": [1,0,1]}]})"), "solids[0].max");
  EXPECT_EQ(refusedField(R"({"volume": "a", "solids": [{"type": "sphere", "center": [0,0,0], "radius": 0}]})"),
            "solids[0].radius");
  EXPECT_EQ(refusedField(R"({"volume": "a", "quality": "ultra"})"), "quality");
  EXPECT_EQ(refusedField(R"({"volume": "a", "quality": {"coefficients": 10}})"), "quality.coefficients");
  EXPECT_EQ(refusedField(R"({"volume": "a", "quality": {"coefficients": 516}})"), "quality.coefficients");
  EXPECT_EQ(refusedField(R"({"volume": "a", "quality": {"coefficients": 132, "map": "dct"}})"), "quality.coefficients");
  EXPECT_EQ(refusedField(R"({"volume": "a", "quality": {"coefficients": 132, "map": "levels"}})"), "quality.coefficients");
  EXPECT_EQ(parseSceneText(R"({"volume": "a", "quality": {"coefficients": 256}})").quality.coefficients, 256);  // slices
  EXPECT_EQ(refusedField(R"({"volume": "a", "quality": {"map": "wavelets"}})"), "quality.map");
  EXPECT_EQ(refusedField(R"({"volume": "a", "quality": {"view_steps": 100000}})"), "quality.view_steps");
  EXPECT_EQ(refusedField(R"({"volume": "a", "quality": {"samples_per_lookup": 0}})"), "quality.samples_per_lookup");
  EXPECT_EQ(refusedField(R"({"volume": "a", "quality": {"samples_per_lookup": 9}})"), "quality.samples_per_lookup");
  EXPECT_EQ(refusedField(R"({"volume": "a", "quality": {"map_size": 8}})"), "quality.map_size");
  EXPECT_EQ(refusedField(R"({"volume": "a", "method": "pathtrace"})"), "method");
  EXPECT_EQ(refusedField(R"({"volume": "a", "output": {"width": 0}})"), "output.width");
  EXPECT_EQ(refusedField(R"({"volume": "a", "output": {"width": 8192, "height": 8192}})"), "output.width");
  EXPECT_EQ(refusedField(R"({"volume": "a", "output": {"format": "jpg"}})"), "output.format");
  EXPECT_EQ(refusedField(R"({"volume": "a", "output": {"width": 1.5}})"), "output.width");
  EXPECT_EQ(refusedField(R"({"volume": "a", "background": [0, 0]})"), "background");
  EXPECT_EQ(refusedField(R"({"volume": "a", "background": [1e400, 0, 0]})"), "scene");  // not JSON: 1e400 overflows
  EXPECT_EQ(refusedField(R"({"volume": "a",)"), "scene");
  EXPECT_EQ(refusedField(R"([1, 2])"), "scene");
}

TEST(Scene, MessagesSayWhatIsAllowed) {
  try {
    parseSceneText(R"({"volume": "a", "camera": {"fov_y_deg": 200}})");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "camera.fov_y_deg: must be in (0, 180)");
  }
}

// The medium box [-half, half]^3 as the map projections see it (no textures: keys only).
GpuVolume boxVolume(double half) {
  GpuVolume volume;
  for (int i = 0; i < 8; ++i) volume.cornersLocal.push_back({i & 1 ? half : -half, i & 2 ? half : -half, i & 4 ? half : -half});
  volume.diagonalWorld = 2 * half * std::sqrt(3.0);
  return volume;
}

TEST(Scene, LightMapKeyHoldsWhatChangesTheMapAndNothingElse) {
  // A spot just outside the box, whose map follows its 30-degree cone: the box would need a cube.
  const Scene base = parseSceneText(R"({"volume": "a",
      "lights": [{"type": "spot", "position": [1, 2, 3], "direction": [0, -1, 0]}],
      "solids": [{"type": "sphere", "center": [0, 0, 0], "radius": 1}]})");
  const GpuVolume volume = boxVolume(2.5);
  const std::string key = lightMapKey("vol", base, 0, volume);
  auto keyAfter = [&](auto change) {
    Scene s = base;
    change(s);
    return lightMapKey("vol", s, 0, volume);
  };
  // Camera, light colour and intensity, a spot's inner angle, albedo, anisotropy, background,
  // output, method and view steps are applied in the camera pass: the same map.
  EXPECT_EQ(key, keyAfter([](Scene& s) { s.camera = Camera{}; }));
  EXPECT_EQ(key, keyAfter([](Scene& s) { s.lights[0].color = {1, 0, 0}; s.lights[0].intensity = 9; }));
  EXPECT_EQ(key, keyAfter([](Scene& s) { s.lights[0].innerDeg = 5; }));
  // The cone this spot's map is fitted to.
  EXPECT_NE(key, keyAfter([](Scene& s) { s.lights[0].outerDeg = 45; }));
  EXPECT_NE(key, keyAfter([](Scene& s) { s.lights[0].direction = glm::normalize(glm::dvec3(0.1, -1, 0)); }));
  // A spot wider than a frustum can hold (tan 2.5), or far enough off for the box's frustum to
  // be the narrower, keeps the map aimed at the box: its cone changes nothing there.
  auto coneChangesKey = [&](glm::dvec3 position, double outer) {
    Scene s = base;
    s.lights[0].position = position;
    s.lights[0].outerDeg = outer;
    const std::string before = lightMapKey("vol", s, 0, volume);
    s.lights[0].outerDeg = outer - 1;
    s.lights[0].direction = glm::normalize(glm::dvec3(0.1, -1, 0));
    return before != lightMapKey("vol", s, 0, volume);
  };
  EXPECT_FALSE(coneChangesKey({1, 2, 3}, 75));
  EXPECT_FALSE(coneChangesKey({1, 40, 3}, 30));
  EXPECT_TRUE(coneChangesKey({1, 40, 3}, 2));
  EXPECT_EQ(key, keyAfter([](Scene& s) { s.albedo = {0.1, 0.2, 0.3}; s.anisotropy = 0.5; }));
  EXPECT_EQ(key, keyAfter([](Scene& s) { s.background = {1, 1, 1}; s.output.width = 7; s.quality.viewSteps = 9; }));
  EXPECT_EQ(key, keyAfter([](Scene& s) { s.solids[0].albedo = {1, 0, 0}; }));
  // Everything that changes the map: a different key.
  EXPECT_NE(key, lightMapKey("other", base, 0, volume));
  EXPECT_NE(key, keyAfter([](Scene& s) { s.grid = "heat"; }));
  EXPECT_NE(key, keyAfter([](Scene& s) { s.lights[0].position.x += 1e-9; }));
  EXPECT_NE(key, keyAfter([](Scene& s) { s.lights[0].type = LightType::Point; }));
  EXPECT_NE(key, keyAfter([](Scene& s) { s.densityScale = 2; }));
  EXPECT_NE(key, keyAfter([](Scene& s) { s.solids[0].radius = 2; }));
  EXPECT_NE(key, keyAfter([](Scene& s) { s.solids.clear(); }));
  EXPECT_NE(key, keyAfter([](Scene& s) { s.quality.mapSize = 128; }));
  EXPECT_NE(key, keyAfter([](Scene& s) { s.quality.coefficients = 8; }));
  EXPECT_NE(key, keyAfter([](Scene& s) { s.quality.map = MapKind::Dct; }));
  EXPECT_NE(key, keyAfter([](Scene& s) { s.quality.lightSteps = 7; }));
  // The view steps set a cube map's faces where they ask for more than the preset's cube size
  // (cubeFaceSize), and a sun's map only through map_size.
  EXPECT_NE(key, keyAfter([](Scene& s) { s.quality.viewSteps = s.quality.cubeMapSize + 44; }));
  Scene sun = base;
  sun.lights[0] = defaultLight();
  Scene sunFiner = sun;
  sunFiner.quality.viewSteps = sun.quality.cubeMapSize + 44;
  EXPECT_EQ(lightMapKey("vol", sun, 0, volume), lightMapKey("vol", sunFiner, 0, volume));
  EXPECT_NE(lightMapKey("vol", sun, 0, volume), keyAfter([](Scene& s) {
              s.lights[0] = defaultLight();
              s.lights[0].direction = glm::normalize(glm::dvec3(1, -1, 0));
            }));
}

}  // namespace
}  // namespace haze
