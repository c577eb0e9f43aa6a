// Closed-form cases: a homogeneous box's alpha, single scattering in a homogeneous slab, and
// a zero density scale. Both methods must match to the stated tolerances.
#include <algorithm>
#include <cmath>
#include <iostream>

#include <glm/gtc/matrix_transform.hpp>

#include "support.h"

namespace haze::test {
namespace {

constexpr double kPi = 3.14159265358979323846;

// SPEC §1's Henyey-Greenstein phase function.
double henyeyGreenstein(double cosTheta, double g) {
  return (1 - g * g) / (4 * kPi * std::pow(1 + g * g - 2 * g * cosTheta, 1.5));
}

// A cube of n^3 voxels of density 1 and voxel size h; its optical depth along an axis is
// sigma * n * h (the one-voxel trilinear ramps on both faces add h/2 each to (n-1) h).
std::filesystem::path homogeneousCube(int n, double h) {
  GridSpec spec;
  spec.max = glm::ivec3(n - 1);
  spec.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(h));
  return writeVdb("cube" + std::to_string(n) + ".vdb", {spec});
}

// Along an axis of the unit cube homogeneousCube(1 / h, h) makes: its density at x (1 on the
// voxel centres 0 .. 1 - h, falling linearly to 0 at -h and 1), and that density's integral
// from -h to x. A trilinear cube's density is the product of the three axes'.
double cubeDensity(double x, double h) { return std::clamp(std::min(x + h, 1 - x) / h, 0.0, 1.0); }

double cubeDensityIntegral(double x, double h) {
  if (x < 0) return std::pow(std::max(x + h, 0.0), 2) / (2 * h);
  if (x < 1 - h) return h / 2 + x;
  return 1 - std::pow(1 - std::min(x, 1.0), 2) / (2 * h);
}

TEST(Analytic, HomogeneousCubeAlphaIsOneMinusExpOfOpticalDepth) {
  const int n = 32;
  const double h = 1.0 / 32, sigma = 1.5;  // optical depth 1.5 along an axis
  auto file = homogeneousCube(n, h);
  for (Method method : {Method::Afm, Method::Dual}) {
    Scene scene;
    scene.method = method;
    scene.lights.clear();
    scene.densityScale = sigma;
    Camera camera;
    camera.position = {0.5 - 0.5 * h, 0.5 - 0.5 * h, 4.0};  // the box's centre, in world units
    camera.forward = {0, 0, -1};
    camera.fovYDeg = 6;
    scene.camera = camera;
    scene.quality = qualityPreset("final");
    scene.output.width = scene.output.height = 33;
    scene.output.transparent = true;
    Image image = renderFile(file, scene);
    double tanHalf = std::tan(glm::radians(camera.fovYDeg) / 2);
    int checked = 0;
    double worst = 0;
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) {
        double px = ((x + 0.5) / image.width * 2 - 1) * tanHalf;
        double py = -((y + 0.5) / image.height * 2 - 1) * tanHalf;
        // Keep rays whose whole path lies where density depends on z alone.
        double reach = 4.0 + 0.5 * h;
        if (std::abs(px) * reach > 0.5 - 2 * h || std::abs(py) * reach > 0.5 - 2 * h) continue;
        double cosTheta = 1.0 / std::sqrt(1 + px * px + py * py);
        double expected = 1 - std::exp(-sigma * n * h / cosTheta);
        worst = std::max(worst, std::abs(image.at(x, y, 3) - expected));
        ++checked;
      }
    EXPECT_GT(checked, 100);
    EXPECT_LT(worst, 1e-3) << methodName(method);
  }
}

// A slab 64x64x8 voxels of voxel size 1/8: thickness 1, lit from above at `angleDeg` from the
// vertical, seen straight down through its centre. Along the view ray tau(z) is the vertical
// optical depth, along the light tau(z)/mu, so
//   L = albedo p(-mu) E (1 - exp(-tauH (1 + 1/mu))) / (1 + 1/mu).
double slabRadiance(double tauH, double mu, double g, double albedo, double E) {
  double cosTheta = -mu;  // light travels down, the camera looks down: toward the camera is up
  double k = 1 + 1 / mu;
  return albedo * henyeyGreenstein(cosTheta, g) * E * (1 - std::exp(-tauH * k)) / k;
}

struct SlabCase {
  double angleDeg, sigma, g;
};

std::ostream& operator<<(std::ostream& out, const SlabCase& c) {
  return out << "angle " << c.angleDeg << ", sigma " << c.sigma << ", g " << c.g;
}

class SlabScattering : public testing::TestWithParam<SlabCase> {};

// Renders the slab's centre pixel and returns its radiance relative error against the closed form.
double slabError(const SlabCase& c, Method method, const Quality& quality);

TEST_P(SlabScattering, MatchesClosedFormWithinOnePercent) {
  for (Method method : {Method::Afm, Method::Dual})
    EXPECT_LT(slabError(GetParam(), method, {"final", 128, 32, 256, 512}), 0.01) << methodName(method);
  // A lookup every fourth view sample: the light's optical depth is linear along a view ray
  // through the slab's interior, so taking it linear between lookups costs only across the
  // half-voxel ramps at its faces.
  Quality fourth{"final", 128, 32, 256, 512, MapKind::Slices, Quality::kAutoLevel, 1, 4};
  EXPECT_LT(slabError(GetParam(), Method::Afm, fourth), 0.01) << "4 samples per lookup";
}

// At the largest step counts the march must still converge: llvmpipe ends a shader's loops
// after 65535 iterations in all, which an unchunked fine march exceeds (a dark, wrong image).
TEST(Analytic, SlabConvergesAtTheStepLimits) {
  for (Method method : {Method::Afm, Method::Dual}) {
    Quality q{"final", 128, Limits::kMaxCoefficients, Limits::kMaxSteps, Limits::kMaxSteps};
    EXPECT_LT(slabError({45, 2.0, 0.2}, method, q), 0.005) << methodName(method);
  }
}

double slabError(const SlabCase& c, Method method, const Quality& quality) {
  const double h = 1.0 / 8;
  GridSpec spec;
  spec.min = {-32, -32, 0};
  spec.max = {31, 31, 7};
  spec.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(h));
  auto file = writeVdb("slab.vdb", {spec});
  Scene scene;
  scene.method = method;
  scene.densityScale = c.sigma;
  scene.albedo = glm::dvec3(0.8);
  scene.anisotropy = c.g;
  Light sun;
  double a = glm::radians(c.angleDeg);
  sun.direction = {std::sin(a), 0, -std::cos(a)};
  sun.intensity = 2;
  scene.lights = {sun};
  Camera camera;
  camera.position = {-0.5 * h, -0.5 * h, 10};
  camera.forward = {0, 0, -1};
  camera.fovYDeg = 1;
  scene.camera = camera;
  scene.quality = quality;
  scene.output.width = scene.output.height = 1;
  Image image = renderFile(file, scene);
  // Thickness: 8 voxels with half-voxel ramps on both faces = 8 h = 1.
  double expected = slabRadiance(c.sigma * 8 * h, std::cos(a), c.g, 0.8, 2);
  double relative = std::abs(image.at(0, 0, 0) - expected) / expected;
  std::cout << methodName(method) << " slab " << c << ": " << image.at(0, 0, 0) << " against " << expected
            << " (relative error " << relative << ")\n";
  return relative;
}

// A slab so dense that its lit skin is 10^-4 to 10^-7 of the step: every view ray sees a half
// space, whose single scattering has a closed form whatever the density profile near the face
// (both optical depths grow with the same tau(z)): albedo p E mu_l / (mu_l + mu_v), which
// slabRadiance reaches as tauH grows. Dual meets it at every step count (the camera pass
// retries optically thick steps shorter, the light march starts small in a dense block); the
// map's own march resolves the skin only as light steps grow, so afm gets there at the most
// steps (docs/STABILITY.md has its table).
TEST(Analytic, StiffSlabConvergesToTheHalfSpaceValue) {
  for (double sigma : {1e3, 1e5, 1e7}) {
    for (int steps : {64, 256, 1024, 4096}) {
      Quality q{"final", 128, 32, steps, steps};
      EXPECT_LT(slabError({45, sigma, 0.0}, Method::Dual, q), 1e-3) << "sigma " << sigma << ", " << steps << " steps";
    }
    Quality most{"final", 128, 32, Limits::kMaxSteps, Limits::kMaxSteps};
    EXPECT_LT(slabError({45, sigma, 0.0}, Method::Afm, most), 0.005) << "afm, sigma " << sigma;
  }
}

INSTANTIATE_TEST_SUITE_P(Cases, SlabScattering,
                         testing::Values(SlabCase{0, 1.0, 0.0}, SlabCase{45, 0.5, 0.0}, SlabCase{60, 2.0, 0.3},
                                         SlabCase{30, 4.0, -0.5}));

// The camera at the centre of a homogeneous cube of optical depth 15 from there to every face,
// a sun straight down, looking along x: the centre pixel's light comes through tau_l = 15 all
// along the ray, so it is E p e^-15 (1 - e^-15), and the background adds e^-15 of itself. So
// dim, it needs what the first march leaves out (camera.comp, leftOut): the background through
// view T 1e-4 where the march stops early would be 100x the image, and afm's map holds the
// light's tau only up to TAU_CUT = 8. The refining pass marches both on.
TEST(Analytic, CameraInsideADenseCubeSeesItsClosedForm) {
  const int n = 32;
  const double h = 1.0 / 32, tau = 15, sigma = 2 * tau / (n * h);
  auto file = homogeneousCube(n, h);
  const double centre = 0.5 - 0.5 * h, background = 0.5, E = 4 * kPi;
  const double expected = (E / (4 * kPi) + background) * std::exp(-tau) * (1 - std::exp(-tau));
  for (Method method : {Method::Afm, Method::Dual}) {
    Scene scene;
    scene.method = method;
    scene.lights = {Light{}};
    scene.lights[0].direction = {0, -1, 0};
    scene.lights[0].intensity = E;
    scene.densityScale = sigma;
    scene.albedo = glm::dvec3(1);
    scene.background = glm::dvec3(background);
    Camera camera;
    camera.position = glm::dvec3(centre);
    camera.forward = {1, 0, 0};
    camera.fovYDeg = 1;
    scene.camera = camera;
    scene.quality = qualityPreset("final");
    scene.output.width = scene.output.height = 3;
    PassTimes times;
    const Image image = renderFile(file, scene, &times);
    const double error = std::abs(image.at(1, 1, 0) - expected) / expected;
    std::cout << methodName(method) << ": the centre pixel " << image.at(1, 1, 0) << " against " << expected << " ("
              << error << "), " << times.march.refinedRays << " rays refined\n";
    EXPECT_LT(error, 0.01) << methodName(method);
    EXPECT_EQ(times.march.refinedRays, 9u) << methodName(method);
    Renderer firstMarchOnly;  // after renderer(), which makes the GL context current
    firstMarchOnly.tuning.refine = false;
    const Image first = firstMarchOnly.renderScene(firstMarchOnly.upload(loadVolume(file)), scene, times);
    EXPECT_GT(first.at(1, 1, 0), 10 * expected) << methodName(method) << ": the first march alone";
  }
}

TEST(Analytic, ZeroDensityScaleRendersExactlyTheBackground) {
  auto file = homogeneousCube(16, 0.1);
  for (Method method : {Method::Afm, Method::Dual}) {
    Scene scene;
    scene.method = method;
    scene.densityScale = 0;
    scene.background = {0.2, 0.3, 0.4};
    scene.output.width = 48;
    scene.output.height = 27;
    Image image = renderFile(file, scene);
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) {
        ASSERT_EQ(image.at(x, y, 0), 0.2f);
        ASSERT_EQ(image.at(x, y, 1), 0.3f);
        ASSERT_EQ(image.at(x, y, 2), 0.4f);
      }
    scene.output.transparent = true;
    Image transparent = renderFile(file, scene);
    for (std::size_t i = 3; i < transparent.rgba.size(); i += 4) ASSERT_EQ(transparent.rgba[i], 0.0f);
  }
}

}  // namespace
}  // namespace haze::test

namespace haze::test {
namespace {

// A point light inside a homogeneous cube, a view ray passing a fraction of a voxel from it:
// SPEC §1's E = I / r^2 with no clamp of r. In a thin cube (sigma L << 1) both transmittances
// are ~1, so for an isotropic point light the pixel is sigma_s I / (4 pi) * int dt / r^2 =
// sigma_s I / (4 pi d) (phi1 - phi0), phi the angle seen from the light. A clamp of r at half a
// voxel would take most of it away. The phase function (g = 0.9) and a spot cone whose edges
// the ray crosses vary as fast as 1 / r^2 near the light, and are integrated with it. In a
// dense cube (optical depth 4 from the light to each face) the light's transmittance falls by
// e^-sigma r over the glow around the light, which `final`'s view steps took as linear across
// each step until they shrank near lights: 0.25-1.1% too dark at 0.01 voxel (as in random
// seeds 227 and 530 of test_reference). Rays 10 voxels down to 0.01 voxel from the light, both
// methods at `final`, within 0.1% (thin; issue 11 asks 0.5%) and 0.3% (dense).
struct NearLightCase {
  const char* name;
  LightType type;
  double anisotropy;
};

TEST(Analytic, PointAndSpotLightsNextToTheViewRayAreIntegratedExactly) {
  const int n = 32;
  const double h = 1.0 / 32, albedo = 0.9;
  auto file = homogeneousCube(n, h);
  const glm::dvec3 light(0.5 - 0.5 * h, 0.5 - 0.5 * h, 0.5 - 0.5 * h);  // the cube's centre
  const NearLightCase cases[] = {{"point", LightType::Point, 0.0},
                                 {"point, g = 0.9", LightType::Point, 0.9},
                                 {"spot down -z, 30-45 degrees", LightType::Spot, 0.0}};
  for (const double sigma : {1e-3, 8.0})
  for (const NearLightCase& c : cases)
    for (double d : {10 * h, 1 * h, 0.3 * h, 0.01 * h}) {
      Light lamp;
      lamp.type = c.type;
      lamp.position = light;
      lamp.intensity = 1;
      lamp.direction = {0, 0, -1};
      lamp.innerDeg = 30;
      lamp.outerDeg = 45;
      // The ray crosses voxel centres z = 0 .. 1 - h, and past them the trilinear ramps to the
      // empty voxels at -h and 1, where the density falls linearly to 0. The integral of
      // rho(z) E p along it, times both transmittances, by Simpson's rule on a grid 60 times
      // finer than the nearest d. At z the light travels along (x - light) / r; the camera is
      // toward +z. rho depends on z alone near the ray, so the light's optical depth from z is
      // sigma (r / |z - light.z|) |P(z) - P(light.z)|, P the integral of rho from -h, and the
      // view's sigma (P(1) - P(z)).
      auto rho = [&](double z) { return cubeDensity(z, h); };
      auto P = [&](double z) { return cubeDensityIntegral(z, h); };
      auto cone = [&](double cosAxis) {
        if (c.type != LightType::Spot) return 1.0;
        const double lo = std::cos(glm::radians(lamp.outerDeg)), hi = std::cos(glm::radians(lamp.innerDeg));
        const double t = std::clamp((cosAxis - lo) / (hi - lo), 0.0, 1.0);
        return t * t * (3 - 2 * t);
      };
      const int panels = 200000;
      const double zLo = -h, zHi = 1, dz = (zHi - zLo) / panels;
      double integral = 0;
      for (int k = 0; k <= panels; ++k) {
        const double z = zLo + k * dz, r2 = d * d + (z - light.z) * (z - light.z), r = std::sqrt(r2);
        const double travelZ = (z - light.z) / r;
        const double dz0 = std::abs(z - light.z);
        const double tauLight = sigma * (dz0 > 1e-12 ? r / dz0 * std::abs(P(z) - P(light.z)) : r * rho(z));
        const double f = rho(z) / r2 * cone(-travelZ) * henyeyGreenstein(travelZ, c.anisotropy) *
                         std::exp(-tauLight - sigma * (P(zHi) - P(z)));
        integral += f * (k == 0 || k == panels ? 1 : k % 2 ? 4 : 2);
      }
      integral *= dz / 3;
      const double expected = albedo * sigma * integral;
      for (Method method : {Method::Afm, Method::Dual}) {
        Scene scene;
        scene.method = method;
        scene.densityScale = sigma;
        scene.albedo = glm::dvec3(albedo);
        scene.anisotropy = c.anisotropy;
        scene.lights = {lamp};
        Camera camera;
        camera.position = light + glm::dvec3(d, 0, 4.0);  // the one pixel's ray runs along -z at distance d
        camera.forward = {0, 0, -1};
        camera.fovYDeg = 1e-3;
        scene.camera = camera;
        scene.quality = qualityPreset("final");
        scene.quality.mapSize = 128;  // the thin cube's map is trivial; a 512-texel cube map costs a minute
        scene.output.width = scene.output.height = 1;
        Image image = renderFile(file, scene);
        const double actual = image.at(0, 0, 0);
        std::cout << c.name << ", sigma " << sigma << ", " << methodName(method) << ", d = " << d / h
                  << " voxel: " << actual << " (expected " << expected << ", " << (actual / expected - 1) * 100 << "%)\n";
        EXPECT_NEAR(actual, expected, (sigma < 1 ? 1e-3 : 3e-3) * expected)
            << c.name << ", sigma " << sigma << ", " << methodName(method) << ", d = " << d / h << " voxel";
      }
    }
}

}  // namespace
}  // namespace haze::test

namespace haze::test {
namespace {

// A shadow's edge across a view ray in a dense homogeneous cube: a sun straight down, an
// opaque box above the cube that shades every point with x below an edge xe, and one view
// ray along +x at height y0. Past the edge each point is lit through sigma rho(x) (P(1) -
// P(y0)), P the integral of the density from the face's ramp (cubeDensityIntegral), so the
// pixel is albedo sigma E p(90 degrees) times the integral over x > xe of rho(x) e^-(sigma P(x)
// + tau_light(x)), by Simpson's rule. At optical depth 8 a unit the light gathered just past
// the edge outweighs the rest, and a view step's visibility taken at its midpoint (as before
// the nineteenth session) was up to 1.4% off at `final` (as in random seed 542 of
// test_reference). Both methods within 0.3%, for edges at several places between the steps.
TEST(Analytic, AShadowsEdgeAcrossAViewStepTakesItsLitShare) {
  const int n = 32;
  const double h = 1.0 / 32, sigma = 8, albedo = 0.9, y0 = 0.8, intensity = 3;
  auto file = homogeneousCube(n, h);
  auto rho = [&](double x) { return cubeDensity(x, h); };
  auto P = [&](double x) { return cubeDensityIntegral(x, h); };
  for (const double edge : {0.2031, 0.3127, 0.4419, 0.5554}) {
    const int panels = 100000;
    const double dx = (1 - edge) / panels;
    double integral = 0;
    for (int k = 0; k <= panels; ++k) {
      const double x = edge + k * dx;
      const double tauLight = sigma * rho(x) * (1 - P(y0));  // rho(y) = 1 around the ray
      integral += rho(x) * std::exp(-sigma * P(x) - tauLight) * (k == 0 || k == panels ? 1 : k % 2 ? 4 : 2);
    }
    integral *= dx / 3;
    const double expected = albedo * sigma * intensity * henyeyGreenstein(0, 0) * integral;
    for (Method method : {Method::Afm, Method::Dual}) {
      Scene scene;
      scene.method = method;
      scene.densityScale = sigma;
      scene.albedo = glm::dvec3(albedo);
      Light sun;
      sun.direction = {0, -1, 0};
      sun.intensity = intensity;
      scene.lights = {sun};
      Solid box;
      box.type = SolidType::Box;
      box.a = {-1, 1.2, -1};
      box.b = {edge, 1.5, 2};
      scene.solids = {box};
      Camera camera;
      camera.position = {-2, y0, 0.5 - 0.5 * h};
      camera.forward = {1, 0, 0};
      camera.fovYDeg = 1e-3;
      scene.camera = camera;
      scene.quality = qualityPreset("final");
      scene.output.width = scene.output.height = 1;
      const double actual = renderFile(file, scene).at(0, 0, 0);
      std::cout << "edge at x = " << edge << ", " << methodName(method) << ": " << actual << " (expected " << expected
                << ", " << (actual / expected - 1) * 100 << "%)\n";
      EXPECT_NEAR(actual, expected, 3e-3 * expected) << "edge at x = " << edge << ", " << methodName(method);
    }
  }
}

}  // namespace
}  // namespace haze::test

namespace haze::test {
namespace {

// The grids of an emitting cube: n^3 voxels of density 1 and voxel size h, and a `heat` grid of
// `value` on the same lattice.
std::vector<GridSpec> emittingCube(int n, double h, std::function<float(glm::ivec3)> value) {
  GridSpec density, heat;
  density.max = heat.max = glm::ivec3(n - 1);
  density.worldFromIndex = heat.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(h));
  heat.name = "heat";
  heat.value = std::move(value);
  return {density, heat};
}

// Emission alone (no lights) at density scale `sigma`, the `heat` grid at intensity 3 in
// `colour`, seen through a 1-degree camera at `position` looking along `forward`.
Scene emissionOnly(Method method, double sigma, glm::dvec3 colour, glm::dvec3 position, glm::dvec3 forward,
                   const char* preset, int pixels) {
  Scene scene;
  scene.method = method;
  scene.lights.clear();
  scene.densityScale = sigma;
  Emission emission;
  emission.grid = "heat";
  emission.color = colour;
  emission.intensity = 3;
  scene.emission = emission;
  Camera camera;
  camera.position = position;
  camera.forward = forward;
  camera.fovYDeg = 1;
  scene.camera = camera;
  scene.quality = qualityPreset(preset);
  scene.output.width = scene.output.height = pixels;
  return scene;
}

// SPEC §1's emission in a homogeneous cube seen along an axis, no lights: with j and sigma
// constant along the ray, L = j (1 - e^{-sigma L}) / sigma, and j L where sigma = 0 (an
// emitting grid where the density grid is empty still shows). Both methods.
TEST(Analytic, HomogeneousEmissionSeenThroughTheMedium) {
  const int n = 32;
  const double h = 1.0 / 32;
  std::vector<GridSpec> grids = emittingCube(n, h, [](glm::ivec3) { return 2.0f; });
  const auto file = writeVdb("emitting-cube.vdb", grids);
  grids[0].value = [](glm::ivec3) { return 0.0f; };
  const auto onlyHeat = writeVdb("emitting-only.vdb", grids);
  const glm::dvec3 colour(1, 0.5, 0.25);
  for (double sigma : {0.0, 1.5}) {
    for (Method method : {Method::Afm, Method::Dual}) {
      const Scene scene = emissionOnly(method, sigma, colour, {0.5 - 0.5 * h, 0.5 - 0.5 * h, 4.0}, {0, 0, -1}, "final", 5);
      Image image = renderFile(sigma > 0 ? file : onlyHeat, scene);
      // Path length n h: the (n - 1) h voxel-centre box plus the two half-voxel ramps, where
      // emission and density ramp together (so sigma L and j L both see n h).
      double length = n * h, j = 3 * 2.0;
      double expected = sigma > 0 ? j * (1 - std::exp(-sigma * length)) / sigma : j * length;
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(image.at(2, 2, c), expected * colour[c], 2e-3 * expected)
            << methodName(method) << ", sigma " << sigma << ", channel " << c;
    }
  }
}

// Emission rising linearly from a camera inside a dense homogeneous cube, no lights: with sigma
// constant and j(t) = j0 + j1 t along the ray, L = (j0 + j1 / sigma) / sigma (the far face, at
// optical depth 55, adds nothing). At `preview` a view step has optical depth about 1 there, and
// reading j at each step's midpoint measured 3.5% off (0.90% at `final`); read where the step's
// view transmittance weighs (shaders/camera.comp, emissionPoint), a step is exact for linear j.
// Both methods.
TEST(Analytic, EmissionRisingInADenseMediumSeenFromInside) {
  const int n = 32;
  const double h = 1.0 / 32, sigma = 110;
  // Linear in x from index 15 on.
  const auto file = writeVdb("emission-ramp.vdb", emittingCube(n, h, [](glm::ivec3 i) { return float(std::max(0, i.x - 15)); }));
  const double centre = 0.5 - 0.5 * h;  // index 15.5: e = 0.5 there, rising 1 / h per unit
  const double j0 = 3 * 0.5, j1 = 3 / h, expected = (j0 + j1 / sigma) / sigma;
  for (const char* preset : {"preview", "final"})
    for (Method method : {Method::Afm, Method::Dual}) {
      const Image image = renderFile(file, emissionOnly(method, sigma, glm::dvec3(1), glm::dvec3(centre), {1, 0, 0}, preset, 3));
      const double error = std::abs(image.at(1, 1, 0) - expected) / expected;
      std::cout << preset << ", " << methodName(method) << ": the centre pixel " << image.at(1, 1, 0) << " against "
                << expected << " (" << error << ")\n";
      EXPECT_LT(error, 0.005) << preset << ", " << methodName(method);
    }
}

}  // namespace
}  // namespace haze::test

#include "blackbody.h"

namespace haze::test {
namespace {

// The blackbody colour: the table measured from Blender 3.4's Cycles
// (scripts/measure-cycles-blackbody) against Cycles' values measured at and between its
// samples, negative channels included, and its own constant at 12000 K and above, (0.826,
// 0.995, 1.566) (intern/cycles/kernel/svm/math_util.h); luminance 1; held constant outside
// [800, 12000] K; sigma_SB T^4 / pi * 1e-6.
TEST(Analytic, BlackbodyColourMatchesCycles) {
  struct Measured {
    double kelvin;
    glm::dvec3 rgb;
  };
  // Cycles' colour, measured as the script does; 1012.5, 1237.5, 4125 and 6375 K lie
  // between samples.
  for (const Measured& m : {Measured{800, {5.413858, -0.203366, -0.08225312}},
                            Measured{1000, {4.601363, 0.03904194, -0.09002727}},
                            Measured{1012.5, {4.556728, 0.05233439, -0.09019953}},
                            Measured{1237.5, {3.86291, 0.2582552, -0.08618615}},
                            Measured{1500, {3.264309, 0.4340467, -0.06423703}},
                            Measured{2000, {2.520095, 0.6468511, 0.02041286}},
                            Measured{3000, {1.770842, 0.8442854, 0.2722227}},
                            Measured{4125, {1.382899, 0.9298437, 0.5642703}},
                            Measured{6375, {1.052807, 0.9831167, 1.015754}},
                            Measured{12000, {0.8262954810464208, 0.9945080501520986, 1.566307710274283}}}) {
    glm::dvec3 rgb = blackbodyColor(m.kelvin);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(rgb[c], m.rgb[c], 2e-3 * std::max(std::abs(m.rgb[c]), 0.5)) << m.kelvin << " " << c;
  }
  for (double kelvin = 800; kelvin <= 12000; kelvin += 37) {
    glm::dvec3 rgb = blackbodyColor(kelvin);
    EXPECT_NEAR(0.2126 * rgb.r + 0.7152 * rgb.g + 0.0722 * rgb.b, 1.0, 1e-3) << kelvin;
  }
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(blackbodyColor(300)[c], blackbodyColor(800)[c]) << c;
    EXPECT_EQ(blackbodyColor(20000)[c], blackbodyColor(12000)[c]) << c;
  }
  // sigma_SB T^4 / pi * 1e-6: at 1000 K, 5.670373e-8 * 1e12 * 1e-6 / pi per unit of luminance.
  EXPECT_NEAR(blackbodyEmission(1000).g / blackbodyColor(1000).g, 5.670373e-2 / M_PI, 1e-9);
}

}  // namespace
}  // namespace haze::test
