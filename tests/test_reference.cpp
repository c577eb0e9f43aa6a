// Both methods against an independent CPU rendering of SPEC §1 (reference.h), on a small
// procedural cloud (a rotated, non-uniformly scaled grid with negative values) and six bundled
// files, through every part of the model: suns, point and spot lights, the phase function from
// g = -0.8 to 0.9, a camera inside the medium and one far off, solids and their shadows, colour
// and blackbody emission from a grid on a transform of its own, with and without lights, a
// stiff medium, active tiles, the background and transparent output. Each method
// is checked at `final`, in both volume layouts, and must come closer to the reference as its
// steps grow. Random scenes (fixed seeds) then combine all of it at once.
#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <map>
#include <random>

#include <glm/gtc/matrix_transform.hpp>
#include <nlohmann/json.hpp>

#include "reference.h"
#include "scene.h"
#include "support.h"
#include "volume.h"

namespace haze::test {
namespace {

// A grid named `name` over the index box [0, last], cubic voxels of `voxel` from `origin`.
GridSpec axisAligned(const char* name, int last, double voxel, glm::dvec3 origin, std::function<float(glm::ivec3)> value) {
  GridSpec spec;
  spec.name = name;
  spec.max = glm::ivec3(last);
  spec.worldFromIndex = glm::translate(glm::dmat4(1.0), origin) * glm::scale(glm::dmat4(1.0), glm::dvec3(voxel));
  spec.value = std::move(value);
  return spec;
}

// A lumpy cloud, about 1 world unit across: a smooth blob whose rim dips below zero (negative
// values count as 0) times a ripple, on a grid turned 35 degrees about (1, 2, 3), with voxels of
// 0.05 x 0.04 x 0.06 and the box off the origin. With it in one file:
// - `heat`, a hot core on a grid of its own: coarser voxels (0.07), axis-aligned, offset;
// - `sparks`, isolated hot voxels 0.02 across (under half the cloud's), some in its empty corners.
std::vector<GridSpec> cloudGrids() {
  GridSpec cloud;
  cloud.max = {19, 24, 15};
  cloud.worldFromIndex = glm::translate(glm::dmat4(1.0), glm::dvec3(0.3, -0.2, 0.1)) *
                         glm::rotate(glm::dmat4(1.0), glm::radians(35.0), glm::normalize(glm::dvec3(1, 2, 3))) *
                         glm::scale(glm::dmat4(1.0), glm::dvec3(0.05, 0.04, 0.06)) *
                         glm::translate(glm::dmat4(1.0), glm::dvec3(-9.5, -12, -7.5));
  cloud.value = [](glm::ivec3 i) {
    const glm::dvec3 p = (glm::dvec3(i) - glm::dvec3(9.5, 12, 7.5)) / glm::dvec3(10, 12.5, 8);
    const double blob = 1.15 - glm::dot(p, p);
    return float(3 * blob * (1 + 0.6 * std::sin(0.9 * i.x) * std::cos(0.7 * i.y + 0.4 * i.z)));
  };
  GridSpec heat = axisAligned("heat", 9, 0.07, {0.02, -0.35, -0.05}, [](glm::ivec3 i) {
    const glm::dvec3 p = (glm::dvec3(i) - 4.5) / 4.5;
    return float(std::max(0.0, 1 - glm::dot(p, p)) * 2 - 0.2);
  });
  GridSpec sparks = axisAligned("sparks", 49, 0.02, {-0.2, -0.7, -0.4}, [](glm::ivec3 i) {
    return (i.x * 7 + i.y * 13 + i.z * 5) % 31 == 0 && (i.x + i.y) % 3 == 0 ? 40.0f : 0.0f;
  });
  return {cloud, heat, sparks};
}

const std::filesystem::path& cloudFile() {
  static const std::filesystem::path file = writeVdb("reference-cloud.vdb", cloudGrids());
  return file;
}

const std::string kCloudCamera = R"("camera": {"position": [0.6, 0.5, 2.2], "look_at": [0.1, -0.3, 0.1], "up": [0, 1, 0], "fov_y_deg": 40}, )";

struct Case {
  const char* name;
  const char* file;  // under tests/data; empty: the procedural cloud
  std::string body;  // the scene's keys but volume, quality and output
  // Relative RMSE against the reference, for either method at `final`: about three times what
  // the worse of them measures (docs/VALIDATION.md), never below 0.1% (for a GPU's texture
  // filtering) nor above 1%, so that a change which loses accuracy fails.
  double tolerance;
  bool transparent = false;
  double stepVoxels = 0.25;  // the reference's march step
};

void PrintTo(const Case& c, std::ostream* out) { *out << c.name; }

std::filesystem::path fileOf(const Case& c) { return *c.file ? dataDir() / c.file : cloudFile(); }

// The case's scene; without a camera, framed on the volume as the renderer frames it.
Scene sceneOf(const Case& c, const std::string& quality) {
  Scene scene = parseSceneText(R"({"volume": "v", )" + c.body + R"(, "quality": )" + quality +
                               R"(, "output": {"width": 48, "height": 32, "transparent": )" +
                               (c.transparent ? "true" : "false") + "}}");
  if (!scene.camera) {
    auto [lo, hi] = loadVolume(fileOf(c)).worldBounds();
    scene.camera = frameCamera(lo, hi);
  }
  return scene;
}

std::vector<Case> cases() {
  return {
      {"sun-forward-scattering", "",
       kCloudCamera + R"("lights": [{"type": "directional", "direction": [-0.4, -1, -0.3], "color": [1, 0.8, 0.6], "intensity": 3}],
          "medium": {"density_scale": 2, "albedo": [0.9, 0.8, 0.7], "anisotropy": 0.6}, "background": [0.05, 0.1, 0.2])",
       0.001},
      {"point-light-inside", "",
       kCloudCamera + R"("lights": [{"type": "point", "position": [0.3, -0.2, 0.1], "intensity": 0.6}],
          "medium": {"density_scale": 1.5})",
       0.001, true},
      {"spot-edge-across-the-cloud", "",
       kCloudCamera + R"("lights": [{"type": "spot", "position": [1.5, 1.2, 0.8], "direction": [-1.2, -1.4, -0.7], "inner_deg": 6,
                      "outer_deg": 16, "intensity": 8}],
          "medium": {"density_scale": 2, "anisotropy": -0.3})",
       0.001},
      {"solids-and-their-shadows", "",
       kCloudCamera + R"("lights": [{"type": "directional", "direction": [-0.3, -1, -0.2], "intensity": 2},
                     {"type": "point", "position": [-0.8, 0.4, 0.9], "color": [0.4, 0.6, 1], "intensity": 1.5}],
          "medium": {"density_scale": 2},
          "solids": [{"type": "plane", "point": [0, -0.75, 0], "normal": [0, 1, 0], "albedo": [0.6, 0.6, 0.5]},
                     {"type": "sphere", "center": [0.55, -0.45, 0.35], "radius": 0.22, "albedo": [0.8, 0.3, 0.3]},
                     {"type": "box", "min": [-0.75, -0.75, -0.3], "max": [-0.45, -0.2, 0.1], "albedo": [0.3, 0.7, 0.3]}])",
       0.001},  // shadows are exact in both methods: afm's map decides only where it is sure
      // A lamp standing on the floor plane and a light on a sphere's surface: each lights what
      // it faces, though the solid it sits on meets every shadow ray at the light itself.
      {"lights-on-the-floor-and-on-a-sphere", "",
       R"("camera": {"position": [2.2, 0.2, 2.6], "look_at": [0.6, -0.7, 0.1], "up": [0, 1, 0], "fov_y_deg": 55},
          "lights": [{"type": "point", "position": [0.3, -1.3, 0.1], "intensity": 3},
                     {"type": "point", "position": [1.2, -0.85, 0.1], "color": [1, 0.6, 0.3], "intensity": 0.5}],
          "medium": {"density_scale": 1},
          "solids": [{"type": "plane", "point": [0, -1.3, 0], "normal": [0, 1, 0]},
                     {"type": "sphere", "center": [1.35, -0.85, 0.1], "radius": 0.15},
                     {"type": "sphere", "center": [0.9, -1.2, 0.3], "radius": 0.1}])",
       0.001},
      {"a-plane-seen-from-behind-through-the-cloud", "",
       R"("camera": {"position": [0.9, -1.7, 1.5], "look_at": [0.2, -0.5, 0.1], "up": [0, 1, 0], "fov_y_deg": 50},
          "lights": [{"type": "directional", "direction": [-0.3, -1, -0.2], "intensity": 2},
                     {"type": "point", "position": [0.7, -1.0, 0.6], "color": [0.4, 0.6, 1], "intensity": 0.5}],
          "medium": {"density_scale": 2},
          "solids": [{"type": "plane", "point": [0, -0.4, 0], "normal": [0.1, 1, 0.1], "albedo": [0.6, 0.6, 0.5]},
                     {"type": "sphere", "center": [0.6, -0.9, 0.2], "radius": 0.12, "albedo": [0.8, 0.3, 0.3]}])",
       0.001},  // SPEC's n is the plane's own: the sun above lights its underside, the point light below does not
      {"colour-emission-on-its-own-grid", "",
       kCloudCamera + R"("lights": [{"type": "directional", "direction": [0, -1, 0], "intensity": 1}], "medium": {"density_scale": 1},
          "emission": {"grid": "heat", "color": [1, 0.45, 0.12], "intensity": 4})",
       0.001},
      {"blackbody-emission", "",
       kCloudCamera + R"("lights": [{"type": "directional", "direction": [0, -1, 0], "intensity": 0.5}], "medium": {"density_scale": 1},
          "emission": {"grid": "heat", "mode": "blackbody", "temperature_scale": 1500, "intensity": 3})",
       0.001},
      {"sparks-finer-than-the-cloud", "",
       kCloudCamera + R"("lights": [{"type": "directional", "direction": [0, -1, 0], "intensity": 0.3}], "medium": {"density_scale": 0.5},
          "emission": {"grid": "sparks", "color": [1, 0.8, 0.3], "intensity": 1})",
       0.01, false, 0.05},
      {"camera-inside-by-matrix-hard-spot-and-sun", "",
       R"("camera": {"matrix": [0.8660254, 0, -0.5, 0, 0, 1, 0, 0, 0.5, 0, 0.8660254, 0, 0.4, -0.15, 0.3, 1], "fov_y_deg": 70},
          "lights": [{"type": "spot", "position": [0.3, 1.2, 0.1], "direction": [0, -1, 0], "inner_deg": 12, "outer_deg": 12,
                      "intensity": 3},
                     {"type": "directional", "direction": [1, -0.2, -0.3], "color": [1, 0.7, 0.4], "intensity": 1}],
          "medium": {"density_scale": 1, "anisotropy": 0.5})",
       0.001, false, 0.1},
      {"spot-inside-the-cloud", "",
       kCloudCamera + R"("lights": [{"type": "spot", "position": [0.25, -0.1, 0.15], "direction": [1, -0.3, 0.4], "inner_deg": 25,
                                     "outer_deg": 40, "color": [0.5, 0.8, 1], "intensity": 0.4}],
          "medium": {"density_scale": 1.5, "anisotropy": 0.3})",
       0.0015},
      // Seen through the cloud at density scale 16, the light lies past where the view is
      // opaque (T < 1e-4), yet the pixels whose rays pass it gather E / r^2 from it: the early
      // stop dropped them (37% off in both methods, and further off with more steps).
      {"point-light-deep-in-a-dense-cloud-seen-through-it", "",
       R"("camera": {"position": [0.76, 1.37, 0.36], "look_at": [0.54, -0.37, 0.28], "up": [0, 1, 0], "fov_y_deg": 27},
          "lights": [{"type": "point", "position": [0.272, -0.2, 0.358], "color": [0.46, 0.53, 0.52], "intensity": 4.7}],
          "medium": {"density_scale": 16.4, "albedo": [0.59, 0.14, 0.8], "anisotropy": -0.41})",
       0.003, false, 0.1},
      // The camera inside the cloud at density scale 11 with one sun (random seed 249), so dim
      // that the background seen through a view transmittance of 1e-4 outweighs the medium:
      // the early stop added it there, 4.2x the image in both methods. And every sample it
      // sees is lit through tau past the map's cut (TAU_CUT), where afm measured 17% off on a
      // transparent background. The REFINE pass (camera.comp, leftOut) marches both on.
      {"camera-inside-a-dense-cloud-lit-through-its-depth", "",
       R"("camera": {"position": [0.365, -0.28, 0.1375], "look_at": [0.3656, -0.072, 0.1221], "up": [0, 1, 0], "fov_y_deg": 15.45},
          "lights": [{"type": "directional", "direction": [-0.9698, 0.4625, 0.6687], "color": [0.838, 0.875, 0.506], "intensity": 4.156}],
          "medium": {"density_scale": 11.15, "albedo": [0.966, 0.582, 0.325], "anisotropy": -0.519},
          "background": [0.18, 0.1975, 0.2117])",
       0.005, false, 0.04},
      // The camera inside the cloud at density scale 5.6 under one sun (random seed 11, seen at
      // `preview`): close up it sees light that crossed the cloud, the deep end of the map rays,
      // where 56 slices measured 0.11% at `preview` (dual 0.033%) and 112 0.047%
      // (Slices.TheDeepEndOfTheMapRaysSeenCloseUp; 0.33% and 0.099% with the knots at shares of
      // tau / (1.25 + tau), until the twenty-sixth session).
      {"camera-inside-a-cloud-under-a-sun", "",
       R"("camera": {"position": [0.14, -0.027, -0.024], "look_at": [0.496, 0.038, -0.065], "up": [0, 1, 0], "fov_y_deg": 22},
          "lights": [{"type": "directional", "direction": [-1.29, -1.23, -1.09], "color": [0.41, 0.8, 0.24], "intensity": 4.9}],
          "medium": {"density_scale": 5.6, "albedo": [0.79, 0.32, 0.99], "anisotropy": -0.51},
          "background": [0.15, 0.1, 0.29])",
       0.0015, false, 0.1},
      // A spot of 4 degrees from outside the cloud: its map is a frustum around its cone.
      {"narrow-spot-from-outside", "",
       kCloudCamera + R"("lights": [{"type": "spot", "position": [1.4, 1.6, -0.6], "direction": [-1.1, -1.8, 0.7], "inner_deg": 2.5,
                                     "outer_deg": 4, "intensity": 60}],
          "medium": {"density_scale": 3, "anisotropy": 0.2})",
       0.0015},
      // A beam 10 degrees across from inside the cloud, seen side-on from its apex outward: each
      // view step's light is integrated in the angle seen from the light, and a 3-point Gauss
      // rule across the cone's jump kept up to a part's share of error whatever the view steps
      // (1.8% at `final`, 0.79% at 1536 steps). The step is now cut to the cone.
      {"hard-narrow-beam-seen-side-on", "",
       R"("camera": {"position": [0.3, -0.2, 1.6], "look_at": [0.3, -0.2, 0.1], "up": [0, 1, 0], "fov_y_deg": 40},
          "lights": [{"type": "spot", "position": [0.1, -0.2, 0.1], "direction": [1, 0.1, 0], "inner_deg": 5, "outer_deg": 5, "intensity": 2}],
          "medium": {"density_scale": 2, "albedo": [0.9, 0.8, 0.7], "anisotropy": 0.2})",
       0.003},
      // The same beam with a soft edge 1 degree wide, narrower than the reference's steps at
      // 0.05 r: the reference now halves them across it.
      {"soft-narrow-beam-seen-side-on", "",
       R"("camera": {"position": [0.3, -0.2, 1.6], "look_at": [0.3, -0.2, 0.1], "up": [0, 1, 0], "fov_y_deg": 40},
          "lights": [{"type": "spot", "position": [0.1, -0.2, 0.1], "direction": [1, 0.1, 0], "inner_deg": 4, "outer_deg": 5, "intensity": 2}],
          "medium": {"density_scale": 2, "albedo": [0.9, 0.8, 0.7], "anisotropy": 0.2})",
       0.003},
      // Eight lights, as many as a scene may hold (Limits::kMaxLights), of every kind: three suns, two
      // point lights outside the box and one inside that is turned off, a soft and a hard spot.
      {"eight-lights-of-every-kind", "",
       kCloudCamera + R"("lights": [{"type": "directional", "direction": [-0.4, -1, -0.3], "color": [1, 0.9, 0.8], "intensity": 2},
                     {"type": "directional", "direction": [0.7, -0.5, 0.2], "color": [0.3, 0.5, 1], "intensity": 1},
                     {"type": "directional", "direction": [0, 1, 0], "intensity": 0.5},
                     {"type": "point", "position": [1.3, -0.5, -0.2], "intensity": 0.6},
                     {"type": "point", "position": [1.2, 0.4, 0.8], "color": [1, 0.5, 0.2], "intensity": 1},
                     {"type": "point", "position": [-0.5, 0.2, 0.3], "intensity": 0},
                     {"type": "spot", "position": [0.3, 1.2, 0.1], "direction": [0, -1, 0], "inner_deg": 10, "outer_deg": 25, "intensity": 3},
                     {"type": "spot", "position": [-0.9, -0.3, 0.9], "direction": [1.2, 0.1, -0.8], "inner_deg": 8, "outer_deg": 8,
                      "intensity": 4}],
          "medium": {"density_scale": 2, "albedo": [0.9, 0.85, 0.8], "anisotropy": 0.6},
          "solids": [{"type": "plane", "point": [0, -0.8, 0], "normal": [0, 1, 0], "albedo": [0.6, 0.6, 0.6]}])",
       0.001},
      {"plane-through-the-cloud-two-suns", "",
       kCloudCamera + R"("lights": [{"type": "directional", "direction": [-0.2, -1, -0.6], "intensity": 2},
                                    {"type": "directional", "direction": [0.8, -0.3, -0.5], "color": [1, 0.5, 0.3], "intensity": 1}],
          "medium": {"density_scale": 2, "anisotropy": -0.2},
          "solids": [{"type": "plane", "point": [0, -0.25, 0], "normal": [0.1, 1, 0.2], "albedo": [0.7, 0.7, 0.7]}],
          "background": [0.02, 0.02, 0.05])",
       0.001},
      {"looking-into-the-sun-g-0-9", "",
       R"("camera": {"position": [0.3, 1.9, 0.6], "look_at": [0.1, -0.3, 0.1], "up": [0, 0, 1], "fov_y_deg": 50},
          "lights": [{"type": "directional", "direction": [0.1, 1, 0.2], "intensity": 3}],
          "medium": {"density_scale": 1, "anisotropy": 0.9})",
       0.001},
      {"back-scattering-point-light-outside", "",
       kCloudCamera + R"("lights": [{"type": "point", "position": [0.7, 0.3, 1.0], "intensity": 0.5}],
          "medium": {"density_scale": 2, "anisotropy": -0.8})",
       0.001},
      {"stiff-cloud-density-scale-300", "",
       kCloudCamera + R"("lights": [{"type": "directional", "direction": [-0.4, -1, -0.3], "intensity": 3}],
          "medium": {"density_scale": 300})",
       0.005, false, 0.05},
      {"far-camera-narrow-fov", "",
       R"("camera": {"position": [300, 200, 800], "look_at": [0.1, -0.3, 0.1], "up": [0, 1, 0], "fov_y_deg": 0.15},
          "lights": [{"type": "directional", "direction": [-0.4, -1, -0.3], "intensity": 3}],
          "medium": {"density_scale": 2})",
       0.001},
      {"emission-without-lights", "",
       kCloudCamera + R"("lights": [], "medium": {"density_scale": 1},
          "emission": {"grid": "heat", "color": [1, 0.45, 0.12], "intensity": 4})",
       0.001, true},
      {"wide-spot-albedo-with-a-zero-channel", "",
       kCloudCamera + R"("lights": [{"type": "spot", "position": [0.3, 0.9, 0.1], "direction": [0, -1, 0.1], "inner_deg": 60,
                                     "outer_deg": 89, "color": [1, 0.2, 0], "intensity": 2}],
          "medium": {"density_scale": 1.5, "albedo": [1, 0, 0.5]})",
       0.001},
      {"real-torus-under-a-sun", "Autodesk_arnold-usd_torus01.vdb",
       R"("lights": [{"type": "directional", "direction": [-1, -1, -0.5], "intensity": 3}],
          "medium": {"density_scale": 0.2, "anisotropy": 0.3})",
       0.0025, false, 0.05},
      {"real-unnamed-thin-cloud", "TakebeUmi_py_stormscape_for_submission_output_cube_fluid_40_frame_0121.vdb",
       R"("lights": [{"type": "directional", "direction": [0.5, -1, 0.2], "intensity": 3}],
          "medium": {"density_scale": 20, "anisotropy": 0.2}, "background": [0.1, 0.1, 0.1])",
       0.0025, false, 0.5},
      {"real-dense-cloud-toward-the-sun", "TakebeUmi_py_stormscape_for_submission_output_cube_fluid_40_frame_0121.vdb",
       denseCloudTowardTheSun(), 0.01, false, 0.1},  // the lit rim: light that left the cloud short of TAU_CUT
      {"real-block-of-active-tiles", "Housz_HSim_writer.vdb",
       R"("lights": [{"type": "directional", "direction": [-0.6, -1, -0.3], "intensity": 3}], "medium": {"density_scale": 0.05})",
       0.002, false, 0.5},
      // A scientific block with negative values (they count as 0) lit by a hard spot at its
      // centre, seen from inside: the cone's edge crosses view rays near its apex.
      {"real-block-with-negative-values-and-a-hard-spot-inside", "tomhepz_scivis-openvdb-blender_grid0.vdb",
       R"("camera": {"position": [22, 6, 26], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 60},
          "lights": [{"type": "spot", "position": [0, 0, 0], "direction": [1, 0.2, 0.6], "inner_deg": 20, "outer_deg": 20,
                      "intensity": 300}],
          "medium": {"density_scale": 0.08})",
       0.005},
      {"real-first-of-three-grids-named-density", "Autodesk_arnold-usd_grids.vdb",
       R"("lights": [{"type": "directional", "direction": [-0.5, -1, -0.3], "intensity": 3}], "medium": {"density_scale": 2})",
       0.001, false, 0.05},
      {"real-fire-lit-from-inside", "PixarAnimationStudios_OpenUSD_densityAndHeat.vdb",
       R"("lights": [{"type": "point", "position": [0, 0, 12], "intensity": 40}], "medium": {"density_scale": 1.5},
          "emission": {"grid": "heat", "mode": "blackbody", "temperature_scale": 2500, "intensity": 4})",
       0.0015, true},
  };
}

// The case's reference image, rendered once per test binary.
const Image& referenceOf(const Case& c) {
  static std::map<std::string, Image> images;
  auto found = images.find(c.name);
  if (found == images.end()) found = images.emplace(c.name, renderReference(fileOf(c), sceneOf(c, R"("final")"), c.stepVoxels)).first;
  return found->second;
}

double maxAlphaDifference(const Image& a, const Image& b) {
  double worst = 0;
  for (std::size_t i = 3; i < a.rgba.size(); i += 4) worst = std::max(worst, double(std::abs(a.rgba[i] - b.rgba[i])));
  return worst;
}

// Both methods render `scene` (at its quality) within `tolerance` of `reference`, relative RMSE
// of linear RGB, alpha within 0.01, every pixel valid; images saved as reference-LABEL-METHOD
// on failure (or with HAZE_SAVE_IMAGES).
void expectBothMethodsMatch(const Case& c, Scene scene, const Image& reference, double tolerance, const std::string& label) {
  for (Method method : {Method::Dual, Method::Afm}) {
    scene.method = method;
    const Image image = renderFile(fileOf(c), scene);
    EXPECT_EQ(invalidPixels(image), 0);
    const double error = relativeRmse(image, reference), alpha = maxAlphaDifference(image, reference);
    std::cout << label << ", " << methodName(method) << " at final: relative RMSE " << error
              << ", largest alpha difference " << alpha << "\n";
    EXPECT_LT(error, tolerance) << methodName(method);
    EXPECT_LT(alpha, 0.01) << methodName(method);
    if (testing::Test::HasFailure() || envFlag("HAZE_SAVE_IMAGES"))
      saveImages("reference-" + label + "-" + methodName(method), image, &reference);
  }
}

class Reference : public testing::TestWithParam<Case> {};

TEST_P(Reference, BothMethodsAtFinalMatchTheIndependentRendering) {
  const Case& c = GetParam();
  Scene scene = sceneOf(c, R"("final")");
  const Image& reference = referenceOf(c);
  const Image coarser = renderReference(fileOf(c), scene, 2 * c.stepVoxels);
  const double referenceSelf = relativeRmse(coarser, reference);
  std::cout << c.name << ": the reference at twice its step is " << referenceSelf << " from it\n";
  ASSERT_LT(referenceSelf, 0.5 * c.tolerance) << "the reference is converged well within the tolerance";
  expectBothMethodsMatch(c, scene, reference, c.tolerance, c.name);
  // The sparse layout too: its brick atlas, and the emission's own texture beside it.
  const Renderer& sparse = withLayout(VolumeLayout::Sparse);
  const Volume volume = loadVolume(fileOf(c), scene.grid, kDefaultMaxVolumeBytes, scene.emission ? scene.emission->grid : "");
  const GpuVolume gpu = sparse.upload(volume);
  ASSERT_TRUE(gpu.sparse);
  PassTimes times;
  const double error = relativeRmse(sparse.renderScene(gpu, scene, times), reference);
  std::cout << c.name << ", " << methodName(scene.method) << " at final, sparse layout: relative RMSE " << error << "\n";
  EXPECT_LT(error, c.tolerance);
}

// Where either method approximates (view and light steps, the map), it converges to the model:
// with view and light steps raised together from `draft`, each method's error against the
// reference shrinks at every step count, on every case.
TEST_P(Reference, BothMethodsConvergeToItAsTheStepsGrow) {
  const Case& c = GetParam();
  const Image& reference = referenceOf(c);
  for (Method method : {Method::Dual, Method::Afm}) {
    std::vector<double> errors;
    for (int steps : {32, 128, 512}) {
      Scene scene = sceneOf(c, R"({"preset": "draft", "view_steps": )" + std::to_string(steps) + R"(, "light_steps": )" +
                                   std::to_string(steps) + "}");
      scene.method = method;
      errors.push_back(relativeRmse(renderFile(fileOf(c), scene), reference));
    }
    std::cout << c.name << ", " << methodName(method) << " at 32 / 128 / 512 steps: " << errors[0] << " / " << errors[1]
              << " / " << errors[2] << "\n";
    EXPECT_LT(errors[1], errors[0]) << methodName(method);
    EXPECT_LT(errors[2], errors[1]) << methodName(method);
  }
}

INSTANTIATE_TEST_SUITE_P(Spec, Reference, testing::ValuesIn(cases()),
                         [](const testing::TestParamInfo<Case>& info) {
                           std::string name = info.param.name;
                           for (char& ch : name) ch = ch == '-' ? '_' : ch;
                           return name;
                         });

Case caseNamed(const std::string& name) {
  const std::vector<Case> all = cases();
  return *std::find_if(all.begin(), all.end(), [&](const Case& k) { return k.name == name; });
}

// The slices follow the light steps past the levels' and the DCT's 128 (Limits::kMaxSlices).
// On the point light deep in the dense cloud afm's error at 384 view steps is its slice count's
// (faces of 128 measure as those of 1024), and with slices capped at 128 it stalled past 1024
// light steps (0.20% at 1024 and at 2048, while dual went on). A light inside takes one slice
// every 4 light steps (insideSliceCount): 128 at 512, and at 2048 as many as its cube map's
// layers hold (340 on llvmpipe, 508 where more fit). From `preview`, whose count for a light
// inside (112) stays below them.
TEST(LightSteps, AfmKeepsConvergingPastAThousand) {
  const Case c = caseNamed("point-light-deep-in-a-dense-cloud-seen-through-it");
  const Image& reference = referenceOf(c);
  std::vector<double> errors;
  for (int lightSteps : {512, 2048}) {
    const Scene scene =
        sceneOf(c, R"({"preset": "preview", "view_steps": 384, "map_size": 128, "light_steps": )" + std::to_string(lightSteps) + "}");
    errors.push_back(relativeRmse(renderFile(fileOf(c), scene), reference));
  }
  std::cout << "afm at 512 / 2048 light steps: " << errors[0] << " / " << errors[1] << "\n";
  EXPECT_LT(errors[1], 0.6 * errors[0]);
}

// A light inside the volume, or the camera inside it, sees the deep end of the map rays close
// up at `preview`: a slice's error is largest there, where the warp knots leave the widest
// segment (tau 3.9 to the cut at 8), and twice the slices at least halve it. A light inside
// takes Quality::slicesInside by itself, 112 instead of 56 (the point light deep in the cloud
// measured 0.26% against 0.95%). A camera inside under a sun keeps 56, since a map is the same
// for every camera (a change of camera is a cache hit), and converges as a scene names more
// (0.047% at 112 against 0.11%).
TEST(Slices, TheDeepEndOfTheMapRaysSeenCloseUp) {
  const Quality preview = qualityPreset("preview");
  auto named = [](int slices) { return R"({"preset": "preview", "coefficients": )" + std::to_string(slices) + "}"; };
  const std::pair<const char*, std::string> cases[] = {
      {"point-light-deep-in-a-dense-cloud-seen-through-it", R"("preview")"},
      {"camera-inside-a-cloud-under-a-sun", named(preview.slicesInside)}};
  for (const auto& [name, more] : cases) {
    const Case c = caseNamed(name);
    const Image& reference = referenceOf(c);
    const double fewer = relativeRmse(renderFile(fileOf(c), sceneOf(c, named(preview.coefficients))), reference);
    const double twice = relativeRmse(renderFile(fileOf(c), sceneOf(c, more)), reference);
    std::cout << name << ", afm at " << preview.coefficients << " / " << preview.slicesInside << " slices: " << fewer << " / "
              << twice << "\n";
    EXPECT_LT(twice, 0.5 * fewer) << name;
  }
}

// A lamp just beneath a box, over a tilted floor: the light grazes the floor along the line
// where the floor rises to the lamp's height, and there the shadow map's four texels around a
// floor point hold the box's underside (0.002 above the lamp) or the floor itself nearer, all
// before the point. The map took that for a shadow and left the line black: afm 18% off at
// `draft`, 1.9% at `preview` (random seed 67). A solid's surface now casts its shadow rays
// exactly, in afm too.
TEST(Solids, AFloorGrazedByALampBeneathABoxIsLitAtEveryPreset) {
  const Case c{"lamp-beneath-a-box", "",
               R"("camera": {"position": [2.72, 2.64, 1.11], "look_at": [0.55, -0.05, -0.11], "up": [0, 1, 0], "fov_y_deg": 77},
                  "lights": [{"type": "point", "position": [0.143, -0.441, 0.087], "color": [0.98, 0.84, 0.24], "intensity": 2.7}],
                  "medium": {"density_scale": 0.33, "albedo": [0.04, 0.91, 0.33], "anisotropy": 0.41},
                  "solids": [{"type": "plane", "point": [0, -0.485, 0], "normal": [0.205, 1, -0.109]},
                             {"type": "box", "min": [-0.165, -0.439, -0.13], "max": [0.479, 0.063, 0.667]}])",
               0.005};
  const Image& reference = referenceOf(c);
  for (const char* preset : {"draft", "preview", "final"}) {
    Scene scene = sceneOf(c, std::string("\"") + preset + "\"");
    for (Method method : {Method::Dual, Method::Afm}) {
      scene.method = method;
      const double error = relativeRmse(renderFile(fileOf(c), scene), reference);
      std::cout << preset << ", " << methodName(method) << ": relative RMSE " << error << "\n";
      EXPECT_LT(error, c.tolerance) << preset << ", " << methodName(method);
    }
  }
}

// A scene JSON point from a vector, and back.
nlohmann::json jsonOf(const glm::dvec3& v) { return nlohmann::json::array({v.x, v.y, v.z}); }
glm::dvec3 pointOf(const nlohmann::json& v) { return glm::dvec3(v[0], v[1], v[2]); }

// A number drawn uniformly from [a, b). std::uniform_real_distribution maps the engine's output
// as each standard library likes; this is libstdc++'s mapping (generate_canonical of two 32-bit
// draws), so a seed makes the same scene with any library.
double uniformDraw(std::mt19937& rng, double a, double b) {
  const double low = double(rng()), high = double(rng());
  const double canonical = std::min((low + high * 4294967296.0) / 18446744073709551616.0, std::nextafter(1.0, 0.0));
  return canonical * (b - a) + a;
}

// A vector of three draws from [a, b), z drawn first: the order GCC gave the arguments of
// glm::dvec3(draw, draw, draw), which C++ leaves unspecified.
glm::dvec3 drawVector(std::mt19937& rng, double a, double b) {
  const double z = uniformDraw(rng, a, b), y = uniformDraw(rng, a, b), x = uniformDraw(rng, a, b);
  return glm::dvec3(x, y, z);
}

// A random scene of every part of the model at once, around the procedural cloud: one to three
// lights of any kind, inside or around it, any phase function, albedo and density scale, the
// camera anywhere (inside too), solids that may overlap, hide lights or be seen from behind,
// emission, transparent output.
nlohmann::json randomScene(std::mt19937& rng) {
  auto uniform = [&](double a, double b) { return uniformDraw(rng, a, b); };
  auto chance = [&](double p) { return uniform(0, 1) < p; };
  auto offset = [&](double r) { return drawVector(rng, -r, r); };
  auto colour = [&] { return jsonOf(drawVector(rng, 0.2, 1)); };
  const glm::dvec3 centre(0.3, -0.2, 0.1);
  auto near = [&](double r) { return centre + r * glm::normalize(offset(1)); };

  nlohmann::json scene;
  scene["camera"] = {{"position", jsonOf(near(chance(0.15) ? uniform(0, 0.4) : uniform(1.2, 4)))},
                     {"look_at", jsonOf(centre + offset(0.3))},
                     {"up", {0, 1, 0}},
                     {"fov_y_deg", uniform(15, 90)}};
  scene["lights"] = nlohmann::json::array();
  for (int n = 1 + int(uniform(0, 3)); n > 0; --n) {
    const double kind = uniform(0, 1);
    const glm::dvec3 position = near(chance(0.4) ? uniform(0, 0.5) : uniform(0.8, 2.5));
    if (kind < 0.35) {
      scene["lights"].push_back({{"type", "directional"}, {"direction", jsonOf(offset(1))}, {"color", colour()}, {"intensity", uniform(0.5, 5)}});
    } else if (kind < 0.7) {
      scene["lights"].push_back({{"type", "point"}, {"position", jsonOf(position)}, {"color", colour()}, {"intensity", uniform(0.1, 3)}});
    } else {
      const double outer = uniform(5, 80), inner = chance(0.2) ? outer : uniform(0, outer);
      scene["lights"].push_back({{"type", "spot"}, {"position", jsonOf(position)},
                                 {"direction", jsonOf(centre - position + offset(0.5))},
                                 {"inner_deg", inner}, {"outer_deg", outer}, {"color", colour()}, {"intensity", uniform(0.5, 5)}});
    }
  }
  scene["medium"] = {{"density_scale", std::exp(uniform(std::log(0.2), std::log(30)))},
                     {"albedo", jsonOf(drawVector(rng, 0, 1))},
                     {"anisotropy", uniform(-0.9, 0.9)}};
  scene["background"] = jsonOf(drawVector(rng, 0, 0.3));
  if (chance(0.5)) {
    const glm::dvec3 low = centre - drawVector(rng, 0, 0.6);
    const glm::dvec3 high = centre + drawVector(rng, 0, 0.6);
    scene["solids"] = {
        {{"type", "plane"}, {"point", {0, uniform(-0.9, -0.3), 0}}, {"normal", {uniform(-0.3, 0.3), 1, uniform(-0.3, 0.3)}}, {"albedo", {0.5, 0.5, 0.5}}},
        {{"type", "sphere"}, {"center", jsonOf(centre + offset(0.5))},
         {"radius", uniform(0.05, 0.3)}, {"albedo", {0.7, 0.6, 0.5}}},
        {{"type", "box"}, {"min", jsonOf(low)}, {"max", jsonOf(high)}, {"albedo", {0.3, 0.6, 0.3}}}};
  }
  if (chance(0.25))
    scene["emission"] = chance(0.5) ? nlohmann::json{{"grid", "heat"}, {"color", {1, 0.45, 0.12}}, {"intensity", 3}}
                                    : nlohmann::json{{"grid", "heat"}, {"mode", "blackbody"}, {"temperature_scale", 1500}, {"intensity", 2}};
  return scene;
}

// What users set on purpose and random draws never hit: a sun along an axis (most often
// straight down), a spot aimed along one, the camera on an axis through the cloud's centre or
// given by its matrix, a light where the camera is, a light on a solid's surface.
nlohmann::json placedOnAxes(nlohmann::json scene, std::mt19937& rng) {
  auto uniform = [&](double a, double b) { return uniformDraw(rng, a, b); };
  auto chance = [&](double p) { return uniform(0, 1) < p; };
  auto axis = [&] {
    if (chance(0.5)) return glm::dvec3(0, -1, 0);
    glm::dvec3 a(0);
    a[int(uniform(0, 3))] = chance(0.5) ? 1 : -1;
    return a;
  };
  const glm::dvec3 centre(0.3, -0.2, 0.1);
  for (auto& light : scene["lights"])
    if (light["type"] != "point" && chance(0.6)) light["direction"] = jsonOf(axis());
  if (chance(0.4)) {
    const glm::dvec3 along = axis();
    const glm::dvec3 up = along.y != 0 ? glm::dvec3(0, 0, 1) : glm::dvec3(0, 1, 0);
    scene["camera"] = {{"position", jsonOf(centre - uniform(0.2, 3) * along)}, {"look_at", jsonOf(centre)}, {"up", jsonOf(up)},
                       {"fov_y_deg", scene["camera"]["fov_y_deg"]}};
  }
  if (chance(0.3)) {
    const nlohmann::json& camera = scene["camera"];
    const glm::dmat4 cameraToWorld = glm::inverse(glm::lookAt(pointOf(camera["position"]), pointOf(camera["look_at"]), pointOf(camera["up"])));
    nlohmann::json matrix = nlohmann::json::array();
    for (int column = 0; column < 4; ++column)
      for (int row = 0; row < 4; ++row) matrix.push_back(cameraToWorld[column][row]);
    scene["camera"] = {{"matrix", matrix}, {"fov_y_deg", scene["camera"]["fov_y_deg"]}};
  }
  for (auto& light : scene["lights"]) {
    if (light["type"] == "directional") continue;
    // A light at the camera only outside the medium: the inverse square is not integrable along
    // a ray that starts at the light.
    if (chance(0.2) && scene["camera"].contains("position") && glm::length(pointOf(scene["camera"]["position"]) - centre) > 1.2)
      light["position"] = scene["camera"]["position"];
    else if (chance(0.15) && scene.contains("solids")) {
      const nlohmann::json& sphere = scene["solids"][1];
      light["position"] = jsonOf(pointOf(sphere["center"]) + sphere["radius"].get<double>() * axis());
    }
  }
  return scene;
}

// The world of a random scene moved, x -> scale x + offset, as a user's scene sits far from
// the origin or in other units: the cloud's grids take the move in their transforms, and the
// scene's medium, lights and emission are rescaled so that the image stays the same (sigma
// and emission per unit length / scale, a point light's intensity * scale^2).
struct Moved {
  double scale;
  glm::dvec3 offset;
};

// The procedural cloud moved, written once per scale.
const std::filesystem::path& movedCloudFile(const Moved& moved) {
  static std::map<double, std::filesystem::path> files;
  auto found = files.find(moved.scale);
  if (found == files.end()) {
    std::vector<GridSpec> grids = cloudGrids();
    const glm::dmat4 move = glm::translate(glm::dmat4(1.0), moved.offset) * glm::scale(glm::dmat4(1.0), glm::dvec3(moved.scale));
    for (GridSpec& grid : grids) grid.worldFromIndex = move * grid.worldFromIndex;
    found = files.emplace(moved.scale, writeVdb("reference-cloud-moved-" + std::to_string(files.size()) + ".vdb", grids)).first;
  }
  return found->second;
}

nlohmann::json movedScene(nlohmann::json scene, const Moved& moved) {
  const auto at = [&](const nlohmann::json& v) { return jsonOf(moved.scale * pointOf(v) + moved.offset); };
  const auto scaled = [](nlohmann::json& value, double factor) { value = value.get<double>() * factor; };
  nlohmann::json& camera = scene["camera"];
  if (camera.contains("matrix")) {
    nlohmann::json& m = camera["matrix"];
    const nlohmann::json origin = at(nlohmann::json::array({m[12], m[13], m[14]}));
    for (int k = 0; k < 3; ++k) m[12 + k] = origin[k];
  } else {
    camera["position"] = at(camera["position"]);
    camera["look_at"] = at(camera["look_at"]);
  }
  for (nlohmann::json& light : scene["lights"])
    if (light.contains("position")) {
      light["position"] = at(light["position"]);
      scaled(light["intensity"], moved.scale * moved.scale);
    }
  scaled(scene["medium"]["density_scale"], 1 / moved.scale);
  if (scene.contains("emission")) scaled(scene["emission"]["intensity"], 1 / moved.scale);
  if (scene.contains("solids"))
    for (nlohmann::json& solid : scene["solids"]) {
      for (const char* key : {"point", "center", "min", "max"})
        if (solid.contains(key)) solid[key] = at(solid[key]);
      if (solid.contains("radius")) scaled(solid["radius"], moved.scale);
    }
  return scene;
}

// Whether any pixel of `image` shows more than black or the plain background (light scattered
// by the medium, a lit solid, the background through the medium).
bool showsSomething(const Image& image, const Scene& scene) {
  const glm::dvec3 plain = scene.output.transparent ? glm::dvec3(0) : scene.background;
  for (std::size_t i = 0; i < image.rgba.size(); i += 4) {
    bool black = true, background = true;
    for (int k = 0; k < 3; ++k) {
      black = black && std::abs(image.rgba[i + k]) <= 1e-6;
      background = background && std::abs(image.rgba[i + k] - plain[k]) <= 1e-6;
    }
    if (!black && !background) return true;
  }
  return false;
}

// Both methods at `final` on the random scene of `seed` (placed on axes too, or not), against
// the reference: within 1%, or twice the reference's own distance from itself at twice its
// step where that is larger (a hard spot's edge through the medium converges slowly in the
// reference too). A scene whose reference shows nothing (the camera inside an unlit box)
// checks nothing: the next draw replaces it.
void expectRandomSceneMatches(int seed, bool onAxes, const Moved* moved = nullptr) {
  std::mt19937 rng(seed);
  Case c{"random", moved ? movedCloudFile(*moved).c_str() : "", "", 0.01};
  Scene scene;
  Image reference;
  for (int draw = 0; draw < 4; ++draw) {
    nlohmann::json body = randomScene(rng);
    if (onAxes) body = placedOnAxes(body, rng);
    if (moved) body = movedScene(body, *moved);
    const std::string text = body.dump();
    c.body = text.substr(1, text.size() - 2);
    c.transparent = uniformDraw(rng, 0, 1) < 0.3;
    c.stepVoxels = body["medium"]["density_scale"].get<double>() * (moved ? moved->scale : 1) > 10 ? 0.1 : 0.25;
    std::cout << "scene: " << text << "\n";
    scene = sceneOf(c, R"("final")");
    reference = renderReference(fileOf(c), scene, c.stepVoxels);
    if (showsSomething(reference, scene)) break;
  }
  ASSERT_TRUE(showsSomething(reference, scene)) << "four draws showed nothing";
  const double referenceSelf = relativeRmse(renderReference(fileOf(c), scene, 2 * c.stepVoxels), reference);
  std::cout << "the reference at twice its step is " << referenceSelf << " from it\n";
  expectBothMethodsMatch(c, scene, reference, std::max(c.tolerance, 2 * referenceSelf), "random-" + std::to_string(seed));
}

class RandomScene : public testing::TestWithParam<int> {};

TEST_P(RandomScene, BothMethodsAtFinalMatchTheReference) { expectRandomSceneMatches(GetParam(), false); }

INSTANTIATE_TEST_SUITE_P(Seeds, RandomScene, testing::Range(1, 9));

class RandomSceneOnAxes : public testing::TestWithParam<int> {};

TEST_P(RandomSceneOnAxes, BothMethodsAtFinalMatchTheReference) { expectRandomSceneMatches(GetParam(), true); }

// 10003: a sphere's silhouette grazes a shadow ray; 20024: a spot lights the cloud around the camera
// from inside it; 10072: a lamp at the camera beside a hard spot (docs/VALIDATION.md).
INSTANTIATE_TEST_SUITE_P(Seeds, RandomSceneOnAxes, testing::Values(10001, 10002, 10003, 10004, 20024, 10072));

// The random scenes placed on axes, the whole world moved off the origin and scaled: 40 times
// larger, 3000 units off (a scene in centimetres far from its origin), and 500 times smaller,
// 50 units off (a cloud 2 mm across in a scene in metres: its voxels 0.1 mm, 500,000 of them
// from the origin, where a float's rounding is 4% of one).
class RandomSceneMoved : public testing::TestWithParam<int> {};

TEST_P(RandomSceneMoved, FortyTimesLargerAndFarOff) {
  const Moved moved{40, {3000, -1200, 2500}};
  expectRandomSceneMatches(GetParam(), true, &moved);
}

TEST_P(RandomSceneMoved, FiveHundredTimesSmallerAndFarOff) {
  const Moved moved{0.002, {-50, 20, 10}};
  expectRandomSceneMatches(GetParam(), true, &moved);
}

INSTANTIATE_TEST_SUITE_P(Seeds, RandomSceneMoved, testing::Values(30001, 30002, 30003));

}  // namespace
}  // namespace haze::test
