// Stiff and extreme cases, in both methods: every pixel finite, radiance >= 0, alpha in [0, 1],
// and afm still close to dual where the case allows a comparison.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <map>

#include <glm/gtc/matrix_transform.hpp>

#include "error.h"
#include "support.h"

namespace haze::test {
namespace {

std::filesystem::path cube(int n, double h, const std::string& name = "") {
  GridSpec spec;
  spec.max = glm::ivec3(n - 1);
  spec.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(h));
  return writeVdb(name.empty() ? "cube" + std::to_string(n) + ".vdb" : name, {spec});
}

Scene smallScene() { return draftScene(48, 27); }

Light pointLight(glm::dvec3 position, double intensity = 1) {
  Light light;
  light.type = LightType::Point;
  light.position = position;
  light.intensity = intensity;
  return light;
}

// A draft scene lit by the most point lights a scene may have, all inside the 16³ cube: one
// cube map each.
Scene pointLightsInside() {
  Scene scene = smallScene();
  scene.lights.clear();
  for (int i = 0; i < Limits::kMaxLights; ++i)
    scene.lights.push_back(pointLight(glm::dvec3(0.3 + 0.05 * i, 0.45, 0.5), 0.05));
  return scene;
}

// A 16³ checkerboard of density 1000 every third voxel (by x + y + z) and 0.5 between: shadows
// sharp at the voxel scale.
std::filesystem::path checkerboard() {
  GridSpec spec;
  spec.max = glm::ivec3(15);
  spec.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(1.0 / 16));
  spec.value = [](glm::ivec3 i) { return (i.x + i.y + i.z) % 3 == 0 ? 1000.0f : 0.5f; };
  return writeVdb("checkerboard.vdb", {spec});
}

// Renders with both methods at the scene's quality and with dual at fine steps (the
// reference), checks every pixel of each, and checks that afm is no further from the reference
// than dual at the same quality is, give or take 3% relative RMSE: the draft map's own budget.
// Returns afm's relative RMSE against dual at the same quality: the difference the map makes.
// `boundError` false: the case is too stiff for both methods at draft quality (issue 4's
// stability work); only validity is checked and the errors are printed.
double checkBoth(const std::filesystem::path& file, Scene scene, const std::string& name, bool boundError = true,
                 double dualFactor = 1.25) {
  scene.method = Method::Afm;
  Image afm = renderFile(file, scene);
  scene.method = Method::Dual;
  Image dual = renderFile(file, scene);
  scene.quality.lightSteps = scene.quality.viewSteps = 1024;
  Image reference = renderFile(file, scene);
  EXPECT_EQ(invalidPixels(afm), 0) << name << " (afm)";
  EXPECT_EQ(invalidPixels(dual), 0) << name << " (dual)";
  EXPECT_EQ(invalidPixels(reference), 0) << name << " (reference)";
  double error = relativeRmse(afm, dual);
  double afmError = relativeRmse(afm, reference), dualError = relativeRmse(dual, reference);
  std::cout << name << ": relative RMSE of afm against dual " << error << "; against fine dual: afm " << afmError
            << ", dual " << dualError << "\n";
  if (boundError) {
    EXPECT_LE(afmError, dualFactor * dualError + 0.03) << name;
  }
  if (testing::Test::HasFailure() || envFlag("HAZE_SAVE_IMAGES")) saveImages("stability-" + name, afm, &dual);
  return error;
}

TEST(Stability, VeryDenseMedium) {
  Scene scene = smallScene();
  scene.densityScale = 1e4;
  // Only the lit skin of the cube scatters, far thinner than a step. The camera pass retries
  // optically thick steps shorter and dual's light march starts small in a dense block, so
  // dual at draft is 0.24 from the fine reference (it was 0.66); the slices map is as close
  // (0.24), its knots crowding into the skin. The DCT's series cannot follow the skin: 0.68.
  checkBoth(cube(16, 1.0 / 16), scene, "dense");
  scene.quality.map = MapKind::Dct;
  checkBoth(cube(16, 1.0 / 16), scene, "dense-dct", true, 3.0);
}

TEST(Stability, ExtremeAnisotropy) {
  for (double g : {0.99, -0.99}) {
    Scene scene = smallScene();
    scene.anisotropy = g;
    scene.densityScale = 2;
    Light light;
    light.direction = glm::normalize(glm::dvec3(0.2, 0.1, -1));  // toward the camera's view for g > 0
    scene.lights = {light};
    EXPECT_LT(checkBoth(cube(16, 1.0 / 16), scene, "anisotropy"), 0.05) << g;
  }
}

TEST(Stability, LightGrazingTheBox) {
  Scene scene = smallScene();
  scene.densityScale = 3;
  Light light;
  light.direction = {1, 0, 0};  // exactly parallel to four faces
  scene.lights = {light};
  EXPECT_LT(checkBoth(cube(16, 1.0 / 16), scene, "grazing"), 0.05);
}

TEST(Stability, PointLightAndCameraInsideTheVolume) {
  Scene scene = smallScene();
  scene.densityScale = 1;
  const double centre = 0.5 - 0.5 / 16;
  scene.lights = {pointLight(glm::dvec3(centre), 0.2)};
  Camera camera;
  camera.position = glm::dvec3(centre, centre, centre + 0.2);
  camera.forward = {0, 0, -1};
  camera.fovYDeg = 90;
  scene.camera = camera;
  EXPECT_LT(checkBoth(cube(16, 1.0 / 16), scene, "inside"), 0.1);
  // The light exactly at the camera.
  scene.lights = {pointLight(camera.position, 0.2)};
  EXPECT_LT(checkBoth(cube(16, 1.0 / 16), scene, "light-at-camera"), 0.1);
  // The light exactly at a voxel centre and on the one pixel's view ray (d = 0: the ray's
  // inverse-square integral takes d = 1e-5 of the diagonal, so the pixel is bright but finite).
  scene.lights = {pointLight(glm::dvec3(0.5), 0.2)};
  camera.position = glm::dvec3(0.5, 0.5, 0.7);
  scene.camera = camera;
  scene.output.width = scene.output.height = 1;
  EXPECT_LT(checkBoth(cube(16, 1.0 / 16), scene, "light-on-the-ray"), 0.1);
}

// Eight point lights inside the volume: eight cube maps. With 64 slices they need 8 x 6 x 64
// layers of one 3D texture, more than llvmpipe's 2048: the render is refused as a scene error
// naming `lights` and saying what to change, never a GPU failure; with the levels map it
// renders. A GPU with larger 3D textures renders both. (16-texel maps keep the test quick.)
TEST(Stability, ManyCubeMappedLightsAreRefusedClearlyOrRendered) {
  Scene scene = pointLightsInside();
  scene.quality.mapSize = 16;
  scene.quality.coefficients = Limits::kMaxCoefficients;
  PassTimes times;
  try {
    EXPECT_EQ(invalidPixels(renderFile(cube(16, 1.0 / 16), scene, &times)), 0);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidScene) << e.what();
    EXPECT_EQ(e.subject(), "lights") << e.what();
    EXPECT_NE(std::string(e.what()).find("quality.map \"levels\""), std::string::npos) << e.what();
    for (const auto& [pass, ms] : times.ms) EXPECT_EQ(pass.rfind("light_map", 0), std::string::npos) << "refused after building maps";
    renderer().clearErrors();
  }
  scene.quality.map = MapKind::Levels;
  EXPECT_EQ(invalidPixels(renderFile(cube(16, 1.0 / 16), scene)), 0);
}

// Maps beyond the memory limit (Limits::kMaxMapBytes) are refused before any is built, naming
// quality.map_size: eight cube maps of 2048 texels a side would take 9 GiB. The levels map
// keeps the layer count within llvmpipe's, so the memory check is the one that refuses.
TEST(Stability, MapsBeyondTheMemoryLimitAreRefusedBeforeAnyIsBuilt) {
  Scene scene = pointLightsInside();
  scene.quality.mapSize = Limits::kMaxMapSize;
  scene.quality.mapSizeGiven = true;  // every face at it, cube maps too
  scene.quality.map = MapKind::Levels;
  PassTimes times;
  try {
    renderFile(cube(16, 1.0 / 16), scene, &times);
    ADD_FAILURE() << "rendered";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidScene) << e.what();
    EXPECT_EQ(e.subject(), "quality.map_size") << e.what();
    EXPECT_NE(std::string(e.what()).find("MiB limit"), std::string::npos) << e.what();
  }
  for (const auto& [pass, ms] : times.ms) EXPECT_EQ(pass.rfind("light_map", 0), std::string::npos) << "refused after building maps";
}

TEST(Stability, OneVoxelGrid) {
  GridSpec spec;
  spec.value = [](glm::ivec3) { return 50.0f; };
  auto file = writeVdb("one.vdb", {spec});
  Scene scene = smallScene();
  EXPECT_LT(checkBoth(file, scene, "one-voxel"), 0.05);
}

TEST(Stability, EmptyGridRendersTheBackground) {
  Scene scene = smallScene();
  scene.background = {0.1, 0.2, 0.3};
  for (Method method : {Method::Afm, Method::Dual}) {
    scene.method = method;
    Image image = renderFile(dataDir() / "Housz_HSim_test.vdb", scene);
    for (std::size_t i = 0; i < image.rgba.size(); i += 4) {
      ASSERT_EQ(image.rgba[i], 0.1f);
      ASSERT_EQ(image.rgba[i + 3], 1.0f);
    }
  }
}

TEST(Stability, SharpDensityStep) {
  // Optical depth 50 across the first tenth of the ray, then a soft tail: a step the DCT
  // cannot fit, so the map's cut at TAU_CUT has to carry it.
  const int n = 40;
  const double h = 1.0 / n;
  GridSpec spec;
  spec.max = glm::ivec3(n - 1);
  spec.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(h));
  spec.value = [](glm::ivec3 i) { return i.x < 4 ? 500.0f : 0.5f; };  // 4 voxels: 500 * 0.1 = 50
  auto file = writeVdb("step.vdb", {spec});
  Scene scene = smallScene();
  Light light;
  light.direction = {1, 0, 0};  // through the step first
  scene.lights = {light};
  Camera camera;
  camera.position = {-1.5, 0.5, 2.5};  // sees the lit face of the step and the shadowed rest
  camera.forward = glm::normalize(glm::dvec3(0.5, 0.5, 0.5) - camera.position);
  camera.fovYDeg = 35;
  scene.camera = camera;
  EXPECT_LT(checkBoth(file, scene, "step"), 0.1);
}

TEST(Stability, SolidsSpotLightsAndSeveralLights) {
  Scene scene = smallScene();
  scene.densityScale = 2;
  Solid floor;
  floor.type = SolidType::Plane;
  floor.a = {0, -0.2, 0};
  floor.b = {0, 1, 0};
  Solid ball;
  ball.type = SolidType::Sphere;
  ball.a = {1.2, 0.2, 0.5};
  ball.radius = 0.3;
  Solid block;
  block.type = SolidType::Box;
  block.a = {-0.8, -0.2, 0.2};
  block.b = {-0.3, 0.4, 0.7};
  scene.solids = {floor, ball, block};
  Light sun;
  sun.direction = glm::normalize(glm::dvec3(-0.5, -1, -0.3));
  Light spot = pointLight({0.5, 2.5, 0.5}, 6);
  spot.type = LightType::Spot;
  spot.direction = {0, -1, 0};
  spot.innerDeg = 15;
  spot.outerDeg = 25;
  scene.lights = {sun, spot};
  Camera camera;
  camera.position = {0.5, 1.5, 4};
  camera.forward = glm::normalize(glm::dvec3(0, -1.2, -3.5));
  camera.up = glm::normalize(glm::cross(glm::cross(camera.forward, glm::dvec3(0, 1, 0)), camera.forward));
  camera.fovYDeg = 50;
  scene.camera = camera;
  scene.output.width = 96;
  scene.output.height = 54;
  // The solids' shadow edges are exact in both methods (afm casts a ray where its shadow map is
  // unsure): 0.03% apart, where deciding by the nearest texel alone put them 2.1% apart.
  EXPECT_LT(checkBoth(cube(16, 1.0 / 16), scene, "solids"), 0.003);
}

}  // namespace
}  // namespace haze::test

namespace haze::test {
namespace {

// A cube of n^3 voxels of size h whose index box starts at `origin` world units (a translation).
std::filesystem::path placedCube(int n, double h, glm::dvec3 origin, const std::string& name) {
  GridSpec spec;
  spec.max = glm::ivec3(n - 1);
  spec.worldFromIndex = glm::scale(glm::translate(glm::dmat4(1.0), origin), glm::dvec3(h));
  return writeVdb(name, {spec});
}

// The same scene scaled by `scale` and moved by `offset` must give the same image: the march
// runs in a local frame, so neither tiny nor huge scales nor a far origin cost float precision.
TEST(Stability, TinyAndHugeScalesFarFromTheOriginRenderLikeUnitScale) {
  const int n = 16;
  auto render = [&](double scale, glm::dvec3 offset, Method method) {
    auto file = placedCube(n, scale / n, offset, "placed-" + std::to_string(std::lround(std::log10(scale))) + ".vdb");
    Scene scene = smallScene();
    scene.method = method;
    scene.densityScale = 2.0 / scale;  // the same optical depth at every scale
    Light point = pointLight(offset + scale * glm::dvec3(1.5, 1.2, 1.3), 3 * scale * scale);
    scene.lights = {defaultLight(), point};
    Camera camera;
    camera.position = offset + scale * glm::dvec3(0.5, 0.5, 2.5);
    camera.forward = {0, 0, -1};
    camera.fovYDeg = 40;
    scene.camera = camera;
    return renderFile(file, scene);
  };
  for (Method method : {Method::Afm, Method::Dual}) {
    Image unit = render(1, glm::dvec3(0), method);
    ASSERT_GT(*std::max_element(unit.rgba.begin(), unit.rgba.end()), 0.05f) << "a lit image to compare";
    for (double scale : {1e-4 * n, 1e4 * n}) {  // voxel sizes 1e-4 and 1e4
      Image far = render(scale, glm::dvec3(1e6, -1e6, 1e6), method);
      EXPECT_EQ(invalidPixels(far), 0);
      double error = relativeRmse(far, unit);
      std::cout << methodName(method) << " voxel size " << scale / n << " at 1e6 from the origin: relative RMSE against unit scale "
                << error << "\n";
      EXPECT_LT(error, 1e-3) << methodName(method) << " scale " << scale;
    }
  }
}

TEST(Stability, ExtremeDensitiesAnisotropyAndFieldOfView) {
  auto file = checkerboard();
  Scene scene = smallScene();
  scene.densityScale = 1e5;
  checkBoth(file, scene, "density-1e5-values-1e3", false);
  for (double g : {0.999, -0.999}) {
    Scene s = smallScene();
    s.anisotropy = g;
    s.densityScale = 2;
    checkBoth(cube(16, 1.0 / 16), s, g > 0 ? "anisotropy+0.999" : "anisotropy-0.999");
  }
  Scene narrow = smallScene();
  narrow.densityScale = 2;
  Camera camera;
  camera.position = {0.5, 0.5, 3};
  camera.forward = {0, 0, -1};
  camera.fovYDeg = 0.01;
  narrow.camera = camera;
  checkBoth(cube(16, 1.0 / 16), narrow, "fov-0.01");
}

// The density-1e5 checkerboard of the test above: tau up to 1e8 a voxel.
// With light and view steps doubled together and map_size left to follow them (parseScene),
// each doubling changes the image less than the one before, in both methods, and afm comes
// closer to dual: its 4-texel blend across the shadow edges shrinks with the texels.
TEST(Stability, VoxelSharpShadowsConvergeInBothMethodsAsTheStepsGrow) {
  auto file = checkerboard();
  std::map<Method, std::vector<Image>> images;
  for (int steps : {128, 256, 512, 1024}) {
    Scene scene = parseSceneText(R"({"volume": "checkerboard", "medium": {"density_scale": 1e5}, "quality": {"preset": "draft", )"
                                 R"("light_steps": )" + std::to_string(steps) + R"(, "view_steps": )" + std::to_string(steps) +
                                 R"(}, "output": {"width": 48, "height": 27}})");
    EXPECT_EQ(scene.quality.mapSize, std::max(steps, qualityPreset("draft").mapSize));
    for (Method method : {Method::Afm, Method::Dual}) {
      scene.method = method;
      images[method].push_back(renderFile(file, scene));
      EXPECT_EQ(invalidPixels(images[method].back()), 0);
    }
  }
  for (Method method : {Method::Afm, Method::Dual}) {
    const std::vector<Image>& im = images[method];
    for (std::size_t i = 2; i < im.size(); ++i) {
      double before = relativeRmse(im[i - 1], im[i - 2]), now = relativeRmse(im[i], im[i - 1]);
      std::cout << methodName(method) << ": doubling to " << (128 << i) << " steps changes the image by " << now
                << " (the doubling before: " << before << ")\n";
      EXPECT_LT(now, before) << methodName(method) << " at " << (128 << i) << " steps";
    }
  }
  std::vector<double> afmToDual;
  for (std::size_t i = 0; i < images[Method::Afm].size(); ++i)
    afmToDual.push_back(relativeRmse(images[Method::Afm][i], images[Method::Dual][i]));
  std::cout << "afm against dual at 128 / 256 / 512 / 1024 steps: " << afmToDual[0] << " / " << afmToDual[1] << " / "
            << afmToDual[2] << " / " << afmToDual[3] << "\n";
  EXPECT_LT(afmToDual[3], 0.6 * afmToDual[2]);
  EXPECT_LT(afmToDual[2], 0.6 * afmToDual[1]);
}

TEST(Stability, CameraOnTheBoundaryThinSlabAndRodEndOn) {
  Scene scene = smallScene();
  scene.densityScale = 2;
  Camera onFace;
  onFace.position = {0.5 - 0.5 / 16, 0.5 - 0.5 / 16, 1 - 0.5 / 16 + 0.5 / 16};  // on the medium box's +z face
  onFace.forward = {0, 0, -1};
  onFace.fovYDeg = 60;
  scene.camera = onFace;
  checkBoth(cube(16, 1.0 / 16), scene, "camera-on-boundary");

  GridSpec slab;
  slab.min = {0, 0, 0};
  slab.max = {31, 31, 0};  // one voxel thick
  slab.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(1.0 / 32));
  slab.value = [](glm::ivec3) { return 40.0f; };
  checkBoth(writeVdb("thin-slab.vdb", {slab}), smallScene(), "one-voxel-slab");

  GridSpec rod;
  rod.max = {511, 3, 3};
  rod.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(1.0 / 64));
  Scene endOn = smallScene();
  endOn.densityScale = 0.5;
  Camera camera;
  camera.position = {12, 2.0 / 64, 2.0 / 64};  // on the rod's axis, looking down it
  camera.forward = {-1, 0, 0};
  camera.fovYDeg = 5;
  endOn.camera = camera;
  checkBoth(writeVdb("rod.vdb", {rod}), endOn, "rod-end-on");
}

// The light transmittance the maps reconstruct stays in [0, 1] (clamped) and does not rise
// along a light ray by more than 0.05 (docs/STABILITY.md: the adaptive window aims at 0.03 at
// its check points), on the stiff cases and every preset; the plain series of the same rays
// (the seed's 16 coefficients) rises far more, so the check tells the two apart.
TEST(Stability, LightTransmittanceDoesNotRiseAlongTheRay) {
  GridSpec step;
  step.max = glm::ivec3(39);
  step.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(1.0 / 40));
  step.value = [](glm::ivec3 i) { return i.x < 4 ? 500.0f : 0.5f; };
  struct Stiff {
    std::string name;
    std::filesystem::path file;
    Light light;
    double densityScale;
  };
  Light tilted;
  tilted.direction = glm::normalize(glm::dvec3(1, 0.1, 0.05));
  Light inside = pointLight(glm::dvec3(0.5 - 0.5 / 16), 0.2);
  const std::vector<Stiff> cases = {
      {"density step", writeVdb("rise-step.vdb", {step}), tilted, 1},
      {"dense smoke", dataDir() / "ImageEngine_cortex_smoke.vdb", defaultLight(), 1},
      {"torus", dataDir() / "Autodesk_arnold-usd_torus01.vdb", defaultLight(), 1},
      {"light inside", cube(16, 1.0 / 16), inside, 20},
  };
  const Renderer& haze = renderer();  // creates the context the second renderer needs
  Renderer plain;                     // the DCT series without warp or window, for contrast
  plain.tuning.map.warp = false;
  plain.tuning.map.window = MapWindow::None;
  double plainWorst = 0, levelsWorst = 0, slicesWorst = 0;
  for (const Stiff& c : cases) {
    Volume volume = loadVolume(c.file);
    GpuVolume gpu = haze.upload(volume);
    for (const char* preset : {"draft", "preview", "final"}) {
      if (c.light.type == LightType::Point && std::string(preset) != "draft") continue;  // six faces: slow to read back
      Scene scene;
      scene.quality = qualityPreset(preset);
      scene.lights = {c.light};
      scene.densityScale = c.densityScale;
      PassTimes times;
      MapReport slices = analyseLightMap(haze.buildLightMap(gpu, scene, 0, times));
      scene.quality.map = MapKind::Levels;
      MapReport levels = analyseLightMap(haze.buildLightMap(gpu, scene, 0, times));
      scene.quality.map = MapKind::Dct;
      MapReport report = analyseLightMap(haze.buildLightMap(gpu, scene, 0, times));
      scene.quality.coefficients = 16;  // the seed's
      MapReport before = analyseLightMap(plain.buildLightMap(gpu, scene, 0, times));
      std::cout << c.name << ", " << preset << ": largest rise, slices " << slices.maxRise << ", levels " << levels.maxRise << ", dct "
                << report.maxRise << " (plain series " << before.maxRise << "), mean " << report.meanRise
                << " over " << report.rays << " rays\n";
      EXPECT_GT(slices.rays, 0u) << c.name;
      EXPECT_LE(slices.maxRise, 0.01) << c.name << ", " << preset;
      EXPECT_EQ(slices.rangeViolations, 0u) << c.name << ", " << preset;
      EXPECT_GT(levels.rays, 0u) << c.name;
      EXPECT_GT(report.rays, 0u) << c.name;
      EXPECT_LE(levels.maxRise, 0.01) << c.name << ", " << preset;
      EXPECT_EQ(levels.rangeViolations, 0u) << c.name << ", " << preset;
      EXPECT_LE(report.maxRise, 0.05) << c.name << ", " << preset;
      plainWorst = std::max(plainWorst, before.maxRise);
      levelsWorst = std::max(levelsWorst, levels.maxRise);
      slicesWorst = std::max(slicesWorst, slices.maxRise);
    }
  }
  EXPECT_GT(plainWorst, 0.1) << "the plain series should ring on these cases";
  std::cout << "levels: largest rise " << levelsWorst << "; slices: " << slicesWorst << "\n";
}


// Issue 11's case: a point light inside the Pixar fire's heat grid (as the density, at ten
// times the issue's scale: up to 8 optical depths a voxel), seen from outside. Both methods
// converge as the steps double: the difference between successive step counts shrinks, and
// at `final` each is within 0.5% of dual at 1024 steps (docs/STABILITY.md has the table).
TEST(Stability, PointLightInsideADenseFireConverges) {
  Volume volume = loadVolume(dataDir() / "PixarAnimationStudios_OpenUSD_densityAndHeat.vdb", "heat");
  GpuVolume gpu = renderer().upload(volume);
  auto [lo, hi] = volume.worldBounds();
  const glm::dvec3 centre = 0.5 * (lo + hi);
  Scene scene = draftScene(80, 45);
  scene.densityScale = 15;
  scene.lights = {pointLight(centre + glm::dvec3(0.3, -0.2, 0.4), 40)};
  Camera camera;
  camera.position = centre + glm::dvec3(0, -1.1, 0.15) * glm::length(hi - lo);
  camera.forward = glm::normalize(centre - camera.position);
  camera.up = {0, 0, 1};
  camera.fovYDeg = 40;
  scene.camera = camera;
  PassTimes times;
  auto render = [&](Method method, Quality quality, int steps = 0) {
    Scene s = scene;
    s.method = method;
    if (steps > 0) quality.viewSteps = quality.lightSteps = steps;
    quality.mapSize = 256;  // six faces of 512 texels at 512 light steps cost minutes on llvmpipe
    s.quality = quality;
    Image image = renderer().renderScene(gpu, s, times);
    EXPECT_EQ(invalidPixels(image), 0);
    return image;
  };
  const Quality final = qualityPreset("final");
  const Image reference = render(Method::Dual, final, 1024);
  for (Method method : {Method::Dual, Method::Afm}) {
    const char* name = method == Method::Dual ? "dual" : "afm";
    const Image at128 = render(method, final, 128), at256 = render(method, final, 256), at512 = render(method, final, 512);
    const double coarse = relativeRmse(at256, at128), fine = relativeRmse(at512, at256);
    const double error = relativeRmse(render(method, final), reference);
    std::cout << name << ": 128 -> 256 steps " << coarse << ", 256 -> 512 " << fine << "; final against 1024-step dual "
              << error << "\n";
    EXPECT_LT(fine, 0.5 * coarse) << name;
    EXPECT_LT(error, 0.005) << name;
  }
  if (HasFailure() || envFlag("HAZE_SAVE_IMAGES")) saveImages("point-light-in-fire", reference);
}

}  // namespace
}  // namespace haze::test
