// What a scene does not need does not run, checked from the pass list and the march counts,
// and leaving it out does not change the image.
#include <cmath>
#include <iostream>

#include <glm/gtc/matrix_transform.hpp>

#include "support.h"

namespace haze::test {
namespace {

struct Rendered {
  Image image;
  PassTimes times;
};

Rendered render(const Renderer& r, const GpuVolume& gpu, Scene scene) {
  Rendered out;
  out.image = r.renderScene(gpu, scene, out.times);
  return out;
}

bool ran(const PassTimes& times, const std::string& prefix) {
  for (const auto& [name, ms] : times.ms)
    if (name.rfind(prefix, 0) == 0) return true;
  return false;
}

Scene small() { return draftScene(64, 36); }

// Two dense blobs in opposite corners of a 64^3 box: most of the box is empty.
std::filesystem::path twoBlobs() {
  GridSpec spec;
  spec.max = glm::ivec3(63);
  spec.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(1.0 / 64));
  spec.value = [](glm::ivec3 i) {
    glm::dvec3 p(i);
    bool blob = glm::length(p - glm::dvec3(10)) < 8 || glm::length(p - glm::dvec3(53)) < 8;
    return blob ? 4.0f : 0.0f;
  };
  return writeVdb("two-blobs.vdb", {spec});
}

TEST(LeaveOut, RaysThatMissTheBoxAreNotMarched) {
  Volume volume = loadVolume(twoBlobs());
  GpuVolume gpu = renderer().upload(volume);
  Scene scene = small();
  Camera away;
  away.position = {0.5, 0.5, 3};
  away.forward = {0, 0, 1};  // looking away from the volume
  scene.camera = away;
  Rendered r = render(renderer(), gpu, scene);
  EXPECT_EQ(r.times.march.rays, 64u * 36u);
  EXPECT_EQ(r.times.march.missedBox, r.times.march.rays);
  EXPECT_EQ(r.times.march.samples, 0u);
  scene.camera.reset();  // framed on the volume: most rays enter the box
  Rendered framed = render(renderer(), gpu, scene);
  EXPECT_LT(framed.times.march.missedBox, framed.times.march.rays);
  EXPECT_GT(framed.times.march.samples, 0u);
}

TEST(LeaveOut, EmptyBlocksAreSkippedWithoutChangingTheImage) {
  Volume volume = loadVolume(twoBlobs());
  GpuVolume gpu = renderer().upload(volume);
  Renderer noSkip;
  noSkip.tuning.skipEmpty = false;
  for (Method method : {Method::Afm, Method::Dual}) {
    Scene scene = small();
    scene.method = method;
    // Jumps move the step grid, so the two marches sample the blobs at other points: at fine
    // steps that difference is far below the march's own error.
    scene.quality.viewSteps = 1024;
    Rendered skipped = render(renderer(), gpu, scene);
    Rendered full = render(noSkip, gpu, scene);
    EXPECT_GT(skipped.times.march.emptySkips, 0u);
    EXPECT_EQ(full.times.march.emptySkips, 0u);
    EXPECT_LT(skipped.times.march.samples, full.times.march.samples / 2) << methodName(method);
    EXPECT_LT(relativeRmse(skipped.image, full.image), 5e-3) << methodName(method);
  }
}

TEST(LeaveOut, OpaqueRaysStopEarlyWithoutChangingTheImage) {
  GridSpec spec;
  spec.max = glm::ivec3(15);
  spec.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(1.0 / 16));
  Volume volume = loadVolume(writeVdb("opaque-cube.vdb", {spec}));
  GpuVolume gpu = renderer().upload(volume);
  Renderer noStop;
  noStop.tuning.earlyStop = false;
  Scene scene = small();
  scene.densityScale = 200;  // optical depth 200 across the cube
  Rendered stopped = render(renderer(), gpu, scene);
  Rendered full = render(noStop, gpu, scene);
  EXPECT_GT(stopped.times.march.earlyStops, 0u);
  EXPECT_LT(stopped.times.march.samples, full.times.march.samples / 2);
  EXPECT_LT(relativeRmse(stopped.image, full.image), 1e-3);
}

// The refining pass (camera.comp, leftOut) runs only where what the first march left out
// matters (Analytic.CameraInsideADenseCubeSeesItsClosedForm has one where it does). On the
// smoke at density scale 4 seen from outside, where rays stop early and afm reads lookups past
// its map's cut, it takes no pixel, and the image is the first march's.
TEST(LeaveOut, AnOrdinaryScenesPixelsAreNotRefined) {
  Volume volume = loadVolume(dataDir() / "ImageEngine_cortex_smoke.vdb");
  GpuVolume gpu = renderer().upload(volume);
  Renderer firstMarchOnly;
  firstMarchOnly.tuning.refine = false;
  for (Method method : {Method::Afm, Method::Dual}) {
    Scene scene = small();
    scene.method = method;
    scene.densityScale = 4;
    Rendered refined = render(renderer(), gpu, scene), first = render(firstMarchOnly, gpu, scene);
    EXPECT_GT(refined.times.march.earlyStops, 0u) << methodName(method);
    EXPECT_EQ(refined.times.march.refinedRays, 0u) << methodName(method);
    EXPECT_EQ(relativeRmse(refined.image, first.image), 0.0) << methodName(method);
  }
}

// haze-bench's stand-ins for the map lookup (RenderTuning::mapLookup) change only the lookup:
// each takes the same march as the real one, sample for sample, so their times compare the
// lookups alone. Their images are wrong by design, but valid.
TEST(LeaveOut, LookupStandInsMarchTheSameSamplesAsTheMap) {
  Volume volume = loadVolume(twoBlobs());
  GpuVolume gpu = renderer().upload(volume);
  Scene scene = small();
  Rendered map = render(renderer(), gpu, scene);
  for (MapLookup lookup : {MapLookup::Arithmetic, MapLookup::NearestFetch, MapLookup::TrilinearFetch,
                           MapLookup::KnotFetches}) {
    Renderer standIn;
    standIn.tuning.mapLookup = lookup;
    Rendered r = render(standIn, gpu, scene);
    EXPECT_EQ(invalidPixels(r.image), 0) << int(lookup);
    EXPECT_EQ(r.times.march.samples, map.times.march.samples) << int(lookup);
    EXPECT_EQ(r.times.march.emptySkips, map.times.march.emptySkips) << int(lookup);
    EXPECT_GT(relativeRmse(r.image, map.image), 1e-3) << int(lookup) << ": the stand-in read the map";
  }
}

TEST(LeaveOut, SolidsCostAShadowMapAndSurfaceShadingOnlyWhenPresent) {
  Volume volume = loadVolume(twoBlobs());
  GpuVolume gpu = renderer().upload(volume);
  Scene scene = small();
  Rendered none = render(renderer(), gpu, scene);
  EXPECT_FALSE(ran(none.times, "shadow_map"));
  EXPECT_TRUE(ran(none.times, "light_map_0"));
  EXPECT_EQ(none.times.march.surfaces, 0u);
  Solid floor;
  floor.type = SolidType::Plane;
  floor.a = {0, 0, 0};
  floor.b = {0, 1, 0};
  scene.solids = {floor};
  Camera above;
  above.position = {0.5, 2, 2};
  above.forward = glm::normalize(glm::dvec3(0.5, 0, 0.5) - above.position);
  above.up = glm::normalize(glm::cross(glm::cross(above.forward, glm::dvec3(0, 1, 0)), above.forward));
  scene.camera = above;
  Rendered withFloor = render(renderer(), gpu, scene);
  EXPECT_TRUE(ran(withFloor.times, "shadow_map_0"));
  EXPECT_GT(withFloor.times.march.surfaces, 0u);
}

TEST(LeaveOut, NoLightsNoLightPassAndDualBuildsNoMap) {
  Volume volume = loadVolume(twoBlobs());
  GpuVolume gpu = renderer().upload(volume);
  Scene scene = small();
  scene.lights.clear();
  EXPECT_FALSE(ran(render(renderer(), gpu, scene).times, "light_map"));
  scene = small();
  scene.method = Method::Dual;
  EXPECT_FALSE(ran(render(renderer(), gpu, scene).times, "light_map"));
}

// A light turned off (colour or intensity 0) builds no map, and the march leaves it out: the
// image is, byte for byte, that of the scene without it.
TEST(LeaveOut, DarkLightsCostNothing) {
  Volume volume = loadVolume(twoBlobs());
  GpuVolume gpu = renderer().upload(volume);
  for (Method method : {Method::Afm, Method::Dual}) {
    Scene scene = small();
    scene.method = method;
    Light point;
    point.type = LightType::Point;
    point.position = {0.3, 0.3, 0.3};  // inside the box: a cube map, were it built
    point.intensity = 0;
    Light spot = point;
    spot.type = LightType::Spot;
    spot.direction = {0, -1, 0};
    spot.position = {0.5, 1.5, 0.5};
    spot.intensity = 2;
    spot.color = {0, 0, 0};
    Scene withDark = scene;
    withDark.lights = {point, scene.lights[0], spot};
    Rendered lit = render(renderer(), gpu, scene), dark = render(renderer(), gpu, withDark);
    EXPECT_EQ(dark.image.rgba, lit.image.rgba) << methodName(method);
    EXPECT_EQ(dark.times.march.samples, lit.times.march.samples) << methodName(method);
    EXPECT_FALSE(ran(dark.times, "light_map_0") || ran(dark.times, "light_map_2")) << methodName(method);
    EXPECT_EQ(ran(dark.times, "light_map_1"), method == Method::Afm);
  }
}

TEST(LeaveOut, EachMapIsOnlyAsLargeAsTheQualityAsks) {
  Volume volume = loadVolume(twoBlobs());
  GpuVolume gpu = renderer().upload(volume);
  for (const char* preset : {"draft", "preview", "final"}) {
    Scene scene = small();
    scene.quality = qualityPreset(preset);
    PassTimes times;
    LightMap map = renderer().buildLightMap(gpu, scene, 0, times);
    const Quality& q = scene.quality;
    // Slices: one face (a sun), coefficients R16 slices and two RGBA32F layers of warp knots.
    EXPECT_EQ(map.kind, MapKind::Slices);
    EXPECT_EQ(map.bytes, std::uint64_t(q.mapSize) * q.mapSize * (2 * q.coefficients + 2 * 16)) << preset;
    EXPECT_EQ(map.coefficientCount, q.coefficients);
    // Levels: coefficients / 4 layers of RGBA16 (8 bytes a texel).
    scene.quality.map = MapKind::Levels;
    LightMap levels = renderer().buildLightMap(gpu, scene, 0, times);
    EXPECT_EQ(levels.bytes, std::uint64_t(q.mapSize) * q.mapSize * (q.coefficients / 4) * 8) << preset;
    // DCT: one range layer, one warp layer and coefficients / 4 layers of RGBA32F.
    scene.quality.map = MapKind::Dct;
    LightMap dct = renderer().buildLightMap(gpu, scene, 0, times);
    EXPECT_EQ(dct.bytes, std::uint64_t(q.mapSize) * q.mapSize * (2 + q.coefficients / 4) * 16) << preset;
  }
}

}  // namespace
}  // namespace haze::test

namespace haze::test {
namespace {

// A spot's map covers its cone, not the box: inside the box a spot of up to 68 degrees builds
// one face around its axis where a point light builds six, and its image agrees with dual's
// as a point light's does.
TEST(LeaveOut, ASpotsMapCoversOnlyItsCone) {
  Volume volume = loadVolume(twoBlobs());
  GpuVolume gpu = renderer().upload(volume);
  Scene scene = small();
  Light spot;
  spot.type = LightType::Spot;
  spot.position = glm::dvec3(0.5);  // the box's centre: a point light there needs a cube map
  spot.direction = glm::normalize(glm::dvec3(-1));  // at the blob around voxel 10
  spot.outerDeg = 35;
  spot.innerDeg = 25;
  spot.intensity = 2;
  scene.lights = {spot};
  auto facesOf = [&](const Scene& s) {
    PassTimes times;
    return renderer().buildLightMap(gpu, s, 0, times).projection.params;
  };
  PassTimes times;
  const LightGpu cone = renderer().buildLightMap(gpu, scene, 0, times).projection;
  EXPECT_EQ(cone.params.y, 1.0f) << "one face";
  // As fine in angle as the cube's faces (90 degrees wide) it replaces.
  const double tan35 = std::tan(glm::radians(35.0));
  EXPECT_EQ(cone.map.y, std::ceil(cubeFaceSize(scene.quality) * tan35));
  EXPECT_NEAR(cone.params.w, tan35 * (1 + 4.0 / cone.map.y), 1e-5) << "the cone's tan";
  Scene wide = scene;
  wide.lights[0].outerDeg = 75;  // tan 3.7: wider than a frustum holds
  EXPECT_EQ(facesOf(wide).y, 6.0f);
  Scene point = scene;
  point.lights[0].type = LightType::Point;
  EXPECT_EQ(facesOf(point).y, 6.0f);

  Scene dual = scene;
  dual.method = Method::Dual;
  const double error = relativeRmse(render(renderer(), gpu, scene).image, render(renderer(), gpu, dual).image);
  std::cout << "a spot inside the box through its one-face map, afm against dual at draft: " << error << "\n";
  EXPECT_LT(error, 0.01);  // measured 0.58% on llvmpipe
}

// A fire with emission and no lights: no light pass, and the image is the emission alone;
// the same volume without `emission` renders black (nothing lights it).
TEST(LeaveOut, EmissionWithoutLightsRunsNoLightPass) {
  const auto pixar = dataDir() / "PixarAnimationStudios_OpenUSD_densityAndHeat.vdb";
  Volume volume = loadVolume(pixar, "", kDefaultMaxVolumeBytes, "heat");
  GpuVolume gpu = renderer().upload(volume);
  Scene scene = small();
  scene.lights.clear();
  scene.densityScale = 1.5;
  Emission emission;
  emission.grid = "heat";
  emission.mode = EmissionMode::Blackbody;
  emission.temperatureScale = 1500;
  scene.emission = emission;
  Rendered fire = render(renderer(), gpu, scene);
  EXPECT_FALSE(ran(fire.times, "light_map"));
  EXPECT_EQ(invalidPixels(fire.image), 0);
  double sum = 0;
  for (std::size_t i = 0; i < fire.image.rgba.size(); i += 4) sum += fire.image.rgba[i];
  EXPECT_GT(sum, 0.0) << "the fire glows";
  scene.emission.reset();
  Rendered dark = render(renderer(), gpu, scene);
  double darkSum = 0;
  for (std::size_t i = 0; i < dark.image.rgba.size(); i += 4) darkSum += dark.image.rgba[i];
  EXPECT_EQ(darkSum, 0.0);
}

}  // namespace
}  // namespace haze::test
