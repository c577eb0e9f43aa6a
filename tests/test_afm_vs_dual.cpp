// afm against dual on real volumes: the same camera march, so the difference is the light
// transmittance read from the map instead of marched. Tolerances in docs/VALIDATION.md.
#include <cmath>
#include <iostream>
#include <sstream>

#include "error.h"
#include "gl.h"
#include "support.h"

namespace haze::test {
namespace {

struct RealCase {
  const char* file;
  double densityScale;
  LightType light;
  double tolerance;  // relative RMSE of linear radiance, afm (preview map) against dual
};

std::ostream& operator<<(std::ostream& out, const RealCase& c) {
  return out << c.file << (c.light == LightType::Point ? " point light" : " directional light");
}

class AfmAgainstDual : public testing::TestWithParam<RealCase> {};

TEST_P(AfmAgainstDual, RelativeRmseWithinTolerance) {
  const RealCase c = GetParam();
  Volume volume = loadVolume(dataDir() / c.file);
  GpuVolume gpu = renderer().upload(volume);
  Scene scene;
  scene.densityScale = c.densityScale;
  Light light;
  if (c.light == LightType::Directional) {
    light.direction = glm::normalize(glm::dvec3(-1, -1, -0.5));
    light.intensity = 3;
  } else {
    // A point light off the box's corner, at twice the box's half diagonal from its centre.
    auto [lo, hi] = volume.worldBounds();
    light.type = LightType::Point;
    light.position = 0.5 * (lo + hi) + glm::dvec3(0.7, 0.9, 0.5) * glm::length(hi - lo);
    light.intensity = 3 * glm::dot(hi - lo, hi - lo);
  }
  scene.lights = {light};
  scene.quality = qualityPreset("preview");
  scene.output.width = 160;
  scene.output.height = 90;
  PassTimes times;
  Image afm = renderer().renderScene(gpu, scene, times);
  scene.method = Method::Dual;
  scene.quality.lightSteps = 256;
  Image dual = renderer().renderScene(gpu, scene, times);
  double error = relativeRmse(afm, dual);
  std::cout << c.file << " " << (c.light == LightType::Point ? "point" : "directional") << ": relative RMSE "
            << error << ", max abs " << maxAbsDifference(afm, dual) << "\n";
  EXPECT_EQ(invalidPixels(afm), 0);
  EXPECT_LT(error, c.tolerance);
  std::string name = std::string("afm-vs-dual-") + std::to_string(int(c.light)) + "-" + c.file;
  if (HasFailure() || envFlag("HAZE_SAVE_IMAGES")) saveImages(name, afm, &dual);
}

// The lit rim of a dense cloud seen toward the sun is light whose rays left the cloud short of
// TAU_CUT: each gains most of its last warp segment's share just past the segment's first
// knot, K_6, then a thin tail. K_6 sits midway between two slices (shaders/slices.glsl,
// knotSlice), so every slice count reads that rise alike. At its equal share of u (until the
// sixteenth session) a slice on or next to it read the rise on one side only and leaked
// light: at 640x360, 3.2% at 56 slices and 4.1% at 64 against 1.7% at 60 (docs/RENDERING.md,
// "Slices").
TEST(Slices, EveryCountReadsTheLitRimAlike) {
  Scene scene = parseSceneText(std::string(R"({"volume": "v", )") + denseCloudTowardTheSun() +
                               R"(, "quality": "preview", "output": {"width": 160, "height": 90}})");
  const auto file = dataDir() / "TakebeUmi_py_stormscape_for_submission_output_cube_fluid_40_frame_0121.vdb";
  Scene fine = scene;
  fine.method = Method::Dual;
  fine.quality.lightSteps = fine.quality.viewSteps = 512;
  const Image reference = renderFile(file, fine);
  double lowest = 1, highest = 0;
  for (int slices : {56, 60, 64, 68}) {
    scene.quality.coefficients = slices;
    scene.quality.coefficientsGiven = true;
    const double error = relativeRmse(renderFile(file, scene), reference);
    std::cout << slices << " slices: relative RMSE against dual at 512 steps " << error << "\n";
    lowest = std::min(lowest, error);
    highest = std::max(highest, error);
  }
  EXPECT_LT(highest, 0.03);
  EXPECT_LT(highest, 1.2 * lowest);
}

INSTANTIATE_TEST_SUITE_P(
    RealVolumes, AfmAgainstDual,
    testing::Values(RealCase{"ImageEngine_cortex_smoke.vdb", 1.0, LightType::Directional, 0.010},
                    RealCase{"ImageEngine_cortex_smoke.vdb", 1.0, LightType::Point, 0.011},
                    RealCase{"TakebeUmi_py_stormscape_for_submission_output_cube_fluid_40_frame_0121.vdb", 20.0,
                             LightType::Directional, 0.006},
                    RealCase{"Autodesk_arnold-usd_torus01.vdb", 0.2, LightType::Directional, 0.0015},
                    RealCase{"Autodesk_arnold-usd_torus01.vdb", 0.2, LightType::Point, 0.0015},
                    RealCase{"PixarAnimationStudios_OpenUSD_densityAndHeat.vdb", 2.0, LightType::Point, 0.001}));

}  // namespace
}  // namespace haze::test

namespace haze::test {
namespace {

// Fine marches must run to the end: llvmpipe stops a shader's loops after 65535 iterations in
// all, which a dual march at these step counts passes many times over (the camera pass runs
// in chunks for that; without them dual comes out with dark holes, far from afm).
TEST(FineMarches, DualAndAfmAgreeAtHighStepCounts) {
  Volume volume = loadVolume(dataDir() / "ImageEngine_cortex_smoke.vdb");
  GpuVolume gpu = renderer().upload(volume);
  Scene scene;
  scene.quality = {"final", 256, 32, 2048, 2048};
  scene.output.width = 24;
  scene.output.height = 24;
  PassTimes times;
  Image afm = renderer().renderScene(gpu, scene, times);
  scene.method = Method::Dual;
  Image dual = renderer().renderScene(gpu, scene, times);
  double error = relativeRmse(afm, dual);
  std::cout << "afm against dual at 2048 light and view steps: relative RMSE " << error << "\n";
  EXPECT_LT(error, 0.02);
}

// Several view samples per light lookup (Quality::samplesPerLookup) take the light's optical
// depth linear between lookups: an approximation that must converge to one lookup a sample
// as the view steps grow, since the lookups grow with them.
TEST(SamplesPerLookup, ConvergeToOneLookupASampleAsStepsGrow) {
  Volume volume = loadVolume(dataDir() / "ImageEngine_cortex_smoke.vdb");
  GpuVolume gpu = renderer().upload(volume);
  Scene scene;
  scene.quality = qualityPreset("preview");
  scene.output.width = 80;
  scene.output.height = 45;
  std::vector<double> errors;
  for (int steps : {96, 768}) {
    scene.quality.viewSteps = steps;
    PassTimes times;
    scene.quality.samplesPerLookup = 1;
    Image every = renderer().renderScene(gpu, scene, times);
    scene.quality.samplesPerLookup = 4;
    Image fourth = renderer().renderScene(gpu, scene, times);
    EXPECT_EQ(invalidPixels(fourth), 0);
    errors.push_back(relativeRmse(fourth, every));
    std::cout << steps << " view steps, a lookup every 4 samples against every sample: relative RMSE "
              << errors.back() << "\n";
  }
  EXPECT_GT(errors[0], 0.0);
  EXPECT_LT(errors[1], 0.25 * errors[0]);
}

// The sum of the images of `scene` with each of its lights alone (the background black; alpha,
// which no light changes, the first one's), each at the slice count the scene's maps share
// (a light inside the volume raises it for all: Renderer::fitMaps).
Image sumOfEachLightAlone(const GpuVolume& gpu, const Scene& scene) {
  PassTimes times;
  Image sum;
  Scene fitted = scene;
  renderer().fitMaps(gpu, fitted);
  fitted.quality.coefficientsGiven = true;
  for (const Light& light : scene.lights) {
    Scene alone = fitted;
    alone.lights = {light};
    Image image = renderer().renderScene(gpu, alone, times);
    if (sum.rgba.empty()) sum = image;
    else
      for (std::size_t p = 0; p < sum.rgba.size(); ++p)
        if (p % 4 != 3) sum.rgba[p] += image.rgba[p];
  }
  return sum;
}

// Light adds up: a render with several lights equals the sum of the renders with each light
// alone, in both methods, so each light reads its own map and its own shadow map. The scene
// of tests/scenes/smoke.json: a sun and a point light over a plane.
TEST(Lights, SeveralLightsRenderAsTheSumOfEachAlone) {
  Volume volume = loadVolume(dataDir() / "ImageEngine_cortex_smoke.vdb");
  GpuVolume gpu = renderer().upload(volume);
  Scene scene = parseSceneText(R"({"volume": "smoke",
      "camera": {"position": [85, 60, 135], "look_at": [-7, 38, 0], "up": [0, 1, 0], "fov_y_deg": 45},
      "lights": [{"type": "directional", "direction": [-1, -1, -0.5], "color": [1.0, 0.95, 0.85], "intensity": 3},
                 {"type": "point", "position": [-40, 20, 40], "color": [0.4, 0.6, 1.0], "intensity": 3000}],
      "medium": {"anisotropy": 0.3},
      "solids": [{"type": "plane", "point": [0, -14, 0], "normal": [0, 1, 0], "albedo": [0.6, 0.6, 0.6]}],
      "quality": "preview", "output": {"width": 160, "height": 90}})");
  for (Method method : {Method::Afm, Method::Dual}) {
    scene.method = method;
    PassTimes times;
    EXPECT_LT(relativeRmse(renderer().renderScene(gpu, scene, times), sumOfEachLightAlone(gpu, scene)), 1e-4)
        << methodName(method);
  }
}

// In an isotropic medium without spot lights a point light's view step is integrated in
// closed form (ISOTROPIC_POINTS, renderer.cpp), elsewhere by quadrature in the angle seen from
// the light: a phase function a millionth away from isotropic takes the quadrature, and the
// two must agree, light inside the smoke and light outside it, in both methods.
TEST(Lights, IsotropicPointLightsNeedNoQuadrature) {
  Volume volume = loadVolume(dataDir() / "ImageEngine_cortex_smoke.vdb");
  GpuVolume gpu = renderer().upload(volume);
  Scene scene = parseSceneText(R"({"volume": "smoke",
      "camera": {"position": [70, 45, 70], "look_at": [-7, 40, 0], "up": [0, 1, 0], "fov_y_deg": 45},
      "lights": [{"type": "point", "position": [-7, 40, 0], "intensity": 3000},
                 {"type": "point", "position": [-40, 20, 40], "color": [0.4, 0.6, 1.0], "intensity": 3000}],
      "medium": {"density_scale": 0.5}, "quality": "draft", "output": {"width": 96, "height": 54}})");
  for (Method method : {Method::Afm, Method::Dual}) {
    scene.method = method;
    scene.anisotropy = 0;
    PassTimes times;
    Image closedForm = renderer().renderScene(gpu, scene, times);
    scene.anisotropy = 1e-6;
    Image quadrature = renderer().renderScene(gpu, scene, times);
    ASSERT_EQ(invalidPixels(closedForm), 0);
    double radiance = 0;  // not a blank frame: the mean of RGB
    for (std::size_t k = 0; k < closedForm.rgba.size(); ++k) radiance += k % 4 == 3 ? 0.0 : closedForm.rgba[k];
    EXPECT_GT(radiance / (0.75 * closedForm.rgba.size()), 1e-3) << methodName(method);
    EXPECT_LT(relativeRmse(closedForm, quadrature), 1e-5) << methodName(method);
  }
}

// All lights' slices share one 3D texture (GL_MAX_3D_TEXTURE_SIZE layers, 2048 on llvmpipe), a
// point light inside the volume six faces of it. Eight of them at `final` (200 slices for
// lights inside, 9600 layers) render with as many slices as fit, off the knots: on llvmpipe
// 2048 / 48 faces is 42, so 40, a multiple of 4. A count named by the scene that does not fit
// is refused instead, naming `lights`.
TEST(Lights, SlicesLeftToThePresetFitEightCubeMaps) {
  Volume volume = loadVolume(dataDir() / "Autodesk_arnold-usd_torus01.vdb");
  GpuVolume gpu = renderer().upload(volume);
  auto [lo, hi] = volume.worldBounds();
  std::string lights;
  for (int i = 0; i < Limits::kMaxLights; ++i) {
    const glm::dvec3 p = lo + (hi - lo) * glm::dvec3(0.2 + 0.08 * i, 0.5, 0.4 + 0.03 * i);
    lights += std::string(i ? ", " : "") + R"({"type": "point", "intensity": 0.5, "position": [)" + std::to_string(p.x) +
              ", " + std::to_string(p.y) + ", " + std::to_string(p.z) + "]}";
  }
  auto scene = [&](const std::string& quality) {
    return parseSceneText(R"({"volume": "t", "lights": [)" + lights + R"(], "quality": )" + quality +
                          R"(, "output": {"width": 32, "height": 24}})");
  };
  GLint layers = 0;
  glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &layers);
  const int faces = 6 * Limits::kMaxLights, asked = qualityPreset("final").slicesInside;
  Scene fitted = scene(R"({"preset": "final", "map_size": 32})");
  ASSERT_EQ(fitted.quality.coefficients, qualityPreset("final").coefficients);
  renderer().fitMaps(gpu, fitted);
  const int slices = fitted.quality.coefficients;
  EXPECT_LE(faces * slices, layers);
  EXPECT_TRUE(validSliceCount(slices));
  int next = slices + 4;  // the next count the map could take
  while (!validSliceCount(next)) next += 4;
  EXPECT_TRUE(next > asked || faces * next > layers) << "as many as fit";
  if (layers == 2048) {
    EXPECT_EQ(slices, 40);
  }
  PassTimes times;
  const Image image = renderer().renderScene(gpu, scene(R"({"preset": "final", "map_size": 32})"), times);
  EXPECT_EQ(invalidPixels(image), 0);
  double sum = 0;
  for (std::size_t p = 0; p < image.rgba.size(); p += 4) sum += image.rgba[p];
  EXPECT_GT(sum, 0.0);

  if (faces * Limits::kMaxCoefficients <= layers) return;  // every count fits this GPU
  Scene named = scene(R"({"preset": "final", "map_size": 32, "coefficients": )" + std::to_string(Limits::kMaxCoefficients) + "}");
  try {
    renderer().fitMaps(gpu, named);
    ADD_FAILURE() << "a named count over the layers must be refused";
  } catch (const Error& e) {
    EXPECT_EQ(e.subject(), "lights") << e.what();
  }
}

// A point or spot light inside or around the volume is seen through the deep end of its map
// rays, where a slice's error is largest, so a scene with one that leaves `coefficients` out
// takes the preset's count for it (Quality::slicesInside) or one slice every 4 light steps
// instead of 8 (insideSliceCount), its other lights' maps too (they share the camera pass's
// stack), as far as the 4 GiB of map bytes allow. A sun, a light outside, a light inside turned
// off and a named count keep theirs, whether the camera is inside the box or not (a map is the
// same for every camera: a change of camera is a cache hit), and fitting again changes nothing.
// On the point light deep in the dense cloud at `preview` that count measured 0.26% against
// 0.99% (test_reference's case, 48x32).
TEST(Slices, ALightInsideTakesThePresetsCountForIt) {
  Volume volume = loadVolume(dataDir() / "Autodesk_arnold-usd_torus01.vdb");
  GpuVolume gpu = renderer().upload(volume);
  auto [lo, hi] = volume.worldBounds();
  const glm::dvec3 centre = 0.5 * (lo + hi);
  auto light = [](const std::string& keys, glm::dvec3 p) {
    std::ostringstream out;
    out << "{" << keys << R"(, "position": [)" << p.x << ", " << p.y << ", " << p.z << "]}";
    return out.str();
  };
  const std::string inside = light(R"("type": "point", "intensity": 30)", centre);
  const std::string outside = light(R"("type": "point", "intensity": 30)", centre + glm::dvec3(0, 200, 0));
  const std::string dark = light(R"("type": "point", "intensity": 0)", centre);
  const std::string spot = light(R"("type": "spot", "inner_deg": 10, "outer_deg": 20, "direction": [0, -1, 0])", centre);
  const std::string sun = R"({"type": "directional", "direction": [0.3, -1, 0.2]})";
  std::ostringstream cameraAtCentre;
  cameraAtCentre << R"("camera": {"position": [)" << centre.x << ", " << centre.y << ", " << centre.z << R"(], "look_at": [)"
                 << centre.x + 1 << ", " << centre.y << ", " << centre.z << R"(]}, )";
  const std::string cameraInside = cameraAtCentre.str();
  auto fitted = [&](const std::string& lights, const std::string& quality, const std::string& view = "") {
    Scene scene = parseSceneText(R"({"volume": "t", )" + view + R"("lights": [)" + lights + R"(], "quality": )" + quality + "}");
    renderer().fitMaps(gpu, scene);
    return scene.quality.coefficients;
  };
  for (const char* name : {"draft", "preview", "final"}) {
    const Quality preset = qualityPreset(name);
    const std::string quality = std::string("\"") + name + "\"";
    ASSERT_GT(preset.slicesInside, preset.coefficients) << name;
    EXPECT_TRUE(validSliceCount(preset.slicesInside)) << name;
    EXPECT_EQ(fitted(sun, quality), preset.coefficients) << name;
    EXPECT_EQ(fitted(outside, quality), preset.coefficients) << name;
    EXPECT_EQ(fitted(inside, quality), preset.slicesInside) << name;
    EXPECT_EQ(fitted(spot, quality), preset.slicesInside) << name << ": a spot's cone map from inside";
    EXPECT_EQ(fitted(sun + ", " + inside, quality), preset.slicesInside) << name;
    EXPECT_EQ(fitted(sun + ", " + dark, quality), preset.coefficients) << name << ": a light turned off builds no map";
    EXPECT_EQ(fitted(sun, quality, cameraInside), preset.coefficients) << name << ": the camera changes no map";
    EXPECT_EQ(fitted(inside, quality, cameraInside), preset.slicesInside) << name;
  }
  EXPECT_EQ(fitted(inside, R"({"preset": "preview", "coefficients": 56})"), 56);
  EXPECT_EQ(fitted(sun, R"({"preset": "preview", "light_steps": 512})"), 68) << "one every 8 light steps, off the knots";
  EXPECT_EQ(fitted(inside, R"({"preset": "preview", "light_steps": 512})"), 128) << "one every 4";
  // Faces of 1500 fit 4 GiB at final's 100 slices but not at 200: as many as the bytes allow.
  const int bounded = fitted(inside, R"({"preset": "final", "map_size": 1500})");
  auto bytes = [](int slices) { return 6 * 1500ull * 1500ull * mapTexelBytes(MapKind::Slices, slices); };
  EXPECT_GT(bounded, qualityPreset("final").coefficients);
  EXPECT_LE(bytes(bounded), Limits::kMaxMapBytes);
  EXPECT_GT(bytes(bounded + 4), Limits::kMaxMapBytes);
  Scene twice = parseSceneText(R"({"volume": "t", "lights": [)" + inside + R"(], "quality": "final"})");
  renderer().fitMaps(gpu, twice);
  renderer().fitMaps(gpu, twice);
  EXPECT_EQ(twice.quality.coefficients, qualityPreset("final").slicesInside);
}

// A cube map (a point or spot light inside or around the volume) of a scene that gives no
// map_size takes the preset's cube face size (no coarser than the lookups' spacing), not its
// map size: a point light's light falls as 1 / r^2, so the view sees it mostly near the light,
// where a face's texels are small. It must keep afm as close to a fine dual as the map size
// does. A named size applies to every map; a sun or a frustum map keeps the map size, and a
// sun beside the cube map changes neither (the camera pass stacks maps of different sizes).
TEST(Lights, CubeMapsLeftToThePresetTakeItsCubeSize) {
  const std::filesystem::path file = dataDir() / "Autodesk_arnold-usd_torus01.vdb";
  Volume volume = loadVolume(file);
  GpuVolume gpu = renderer().upload(volume);
  auto [lo, hi] = volume.worldBounds();
  const glm::dvec3 centre = 0.5 * (lo + hi);
  auto vec = [](glm::dvec3 p) {
    std::ostringstream out;
    out << "[" << p.x << ", " << p.y << ", " << p.z << "]";
    return out.str();
  };
  auto point = [&](glm::dvec3 p) { return R"({"type": "point", "intensity": 30, "position": )" + vec(p) + "}"; };
  const std::string inside = point(centre + glm::dvec3(0, 0.5, 0)), outside = point(centre + glm::dvec3(0, 200, 0));
  const std::string sun = R"({"type": "directional", "direction": [0.3, -1, 0.2], "intensity": 0.5})";
  auto scene = [&](const std::string& lights, const std::string& quality) {
    return parseSceneText(R"({"volume": "t", "lights": [)" + lights + R"(], "medium": {"density_scale": 0.2, "anisotropy": 0.3},
        "camera": {"position": )" + vec(centre + glm::dvec3(0, 7, 8.4)) + R"(, "look_at": )" + vec(centre) + R"(, "fov_y_deg": 50},
        "quality": )" + quality + R"(, "output": {"width": 64, "height": 48}})");
  };
  PassTimes times;
  auto faceSize = [&](const Scene& s, int light) { return int(renderer().buildLightMap(gpu, s, light, times).projection.map.y); };
  const Quality preview = qualityPreset("preview");
  ASSERT_LT(preview.cubeMapSize, preview.mapSize);
  EXPECT_EQ(faceSize(scene(inside, R"("preview")"), 0), std::max(preview.cubeMapSize, lookupsPerDiagonal(preview)));
  EXPECT_EQ(faceSize(scene(inside + ", " + sun, R"("draft")"), 0), 64);
  EXPECT_EQ(faceSize(scene(inside + ", " + sun, R"("draft")"), 1), 128);
  EXPECT_EQ(faceSize(scene(outside, R"("draft")"), 0), 128) << "a frustum map";
  EXPECT_EQ(faceSize(scene(inside, R"({"preset": "draft", "view_steps": 100})"), 0), 100) << "the lookups' spacing";
  EXPECT_EQ(faceSize(scene(inside, R"({"preset": "draft", "map_size": 80})"), 0), 80);

  // At draft: 64 texels a face against its map size, 128; and with a sun beside it, the
  // sum of the two alone, each read from its own corner of the stack, for every kind of map.
  const Scene lowered = scene(inside, R"("draft")"), named = scene(inside, R"({"preset": "draft", "map_size": 128})");
  Scene dual = lowered;
  dual.method = Method::Dual;
  dual.quality.viewSteps = dual.quality.lightSteps = 512;
  const Image reference = renderer().renderScene(gpu, dual, times);
  const double loweredError = relativeRmse(renderer().renderScene(gpu, lowered, times), reference);
  const double namedError = relativeRmse(renderer().renderScene(gpu, named, times), reference);
  std::cout << "a point light inside the torus at draft, afm against a fine dual: faces of 64 texels " << loweredError
            << ", of 128 " << namedError << "\n";
  EXPECT_LT(loweredError, 1.1 * namedError);
  for (MapKind kind : kMapKinds) {
    const Scene both = scene(inside + ", " + sun, std::string(R"({"preset": "draft", "map": ")") + mapKindName(kind) + "\"}");
    EXPECT_LT(relativeRmse(renderer().renderScene(gpu, both, times), sumOfEachLightAlone(gpu, both)), 1e-4)
        << mapKindName(kind);
  }
}

// Several lights' maps reach the camera pass stacked in one texture, kept for the next render
// with the same maps: a render whose maps differ, even by one light, must not read the kept
// stack, and one with the same maps reads it. Renders through built maps, twice in a row for
// each of two pairs of suns that share one, each equal to the sum of its suns alone.
TEST(Lights, TheStackedMapsFollowTheLightsFromRenderToRender) {
  Volume volume = loadVolume(dataDir() / "ImageEngine_cortex_smoke.vdb");
  GpuVolume gpu = renderer().upload(volume);
  Scene ab = draftScene(80, 45), ac = ab;
  Light a, b, c;
  a.direction = glm::normalize(glm::dvec3(-1, -1, -0.5));
  b.direction = glm::normalize(glm::dvec3(1, -1, 0.3));
  c.direction = glm::normalize(glm::dvec3(0.2, -1, 1));
  ab.lights = {a, b};
  ac.lights = {a, c};
  PassTimes times;
  const LightMap mapA = renderer().buildLightMap(gpu, ab, 0, times), mapB = renderer().buildLightMap(gpu, ab, 1, times),
                 mapC = renderer().buildLightMap(gpu, ac, 1, times);
  const Image sumAb = sumOfEachLightAlone(gpu, ab), sumAc = sumOfEachLightAlone(gpu, ac);
  // ab, ab (the kept stack), ac, ac (kept), then again.
  for (int render = 0; render < 8; ++render) {
    const bool isAb = render % 4 < 2;
    Image image = isAb ? renderer().render(gpu, ab, {&mapA, &mapB}, times) : renderer().render(gpu, ac, {&mapA, &mapC}, times);
    EXPECT_LT(relativeRmse(image, isAb ? sumAb : sumAc), 1e-4) << "render " << render;
  }
}

}  // namespace
}  // namespace haze::test
