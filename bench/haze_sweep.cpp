// haze-sweep: the error-versus-time study. For three real volumes (dense smoke, thin cloud,
// the sharp-edged Bifrost torus) under a sun and a grazing point light, it varies one
// quality parameter at a time around a base point (the slices map, 256 texels, 48 slices, 128
// light and view steps) for afm (slices, light steps, view steps, view steps at 2 samples per
// lookup, map size; the levels map's and the DCT's values) and dual (light steps, view
// steps), and writes one CSV row per configuration: median milliseconds of the map build and
// of the camera pass (GPU work finished before each clock stops), the error against a
// converged reference (dual at 1024 light and view steps, whose own difference from 2048
// steps is in every row), and the view step in voxels (box diagonal / view_steps / voxel edge).
//   haze-sweep OUT.csv [--runs N] [--width W --height H] [--presets]
// --presets measures the draft, preview and final presets instead of the sweep.
// scripts/plot-error-vs-time draws docs/error-vs-time.png from the CSV.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "command_line.h"
#include "egl_context.h"
#include "renderer.h"
#include "timing.h"

namespace {

using namespace haze;

struct VolumeCase {
  const char* name;
  const char* file;
  double densityScale;
  bool issueSun = false;  // the dense smoke scene of docs/PERFORMANCE.md: its sun only
};

struct Config {
  Method method;
  std::string parameter;  // the one varied
  int value;
  Quality quality;
};

// The three presets, each with both methods: the rows docs/ERROR_VS_TIME.md quotes for them.
std::vector<Config> presetConfigs() {
  std::vector<Config> out;
  int index = 0;
  for (const char* name : {"draft", "preview", "final"}) {
    for (Method method : {Method::Afm, Method::Dual}) out.push_back({method, std::string("preset ") + name, index, qualityPreset(name)});
    ++index;
  }
  return out;
}

std::vector<Config> configs() {
  // The point every series passes through (the study that chose the presets): the slices map,
  // 256 texels, 48 slices, 128 light and view steps. A small map keeps the sweep to minutes on
  // llvmpipe; the map_size series covers 128 to 1024.
  const Quality base{"sweep", 256, 48, 128, 128, MapKind::Slices};
  std::vector<Config> out;
  auto vary = [&](Method method, const std::string& parameter, std::vector<int> values) {
    for (int v : values) {
      Quality q = base;
      q.coefficientsGiven = true;  // measured as named: a light inside would raise a count left out
      if (parameter == "coefficients") q.coefficients = v;
      if (parameter == "light_steps") q.lightSteps = v;
      if (parameter == "view_steps") q.viewSteps = v;
      if (parameter == "view_steps at 2 samples per lookup") q.viewSteps = v, q.samplesPerLookup = 2;
      if (parameter == "map_size") q.mapSize = v, q.mapSizeGiven = true;
      if (parameter == "levels coefficients") q.coefficients = v, q.map = MapKind::Levels;
      if (parameter == "dct coefficients") q.coefficients = v, q.map = MapKind::Dct;
      out.push_back({method, parameter, v, q});
    }
  };
  vary(Method::Afm, "coefficients", {16, 24, 40, 56});
  vary(Method::Afm, "light_steps", {32, 64, 128, 256});
  vary(Method::Afm, "view_steps", {32, 64, 128, 256, 512});
  vary(Method::Afm, "view_steps at 2 samples per lookup", {128, 256, 512});
  vary(Method::Afm, "map_size", {128, 256, 512, 1024});
  vary(Method::Afm, "levels coefficients", {8, 16, 32});  // the previous default, for comparison
  vary(Method::Afm, "dct coefficients", {8, 16, 32});     // the seed's map
  vary(Method::Dual, "light_steps", {16, 32, 64, 128, 256, 512});
  vary(Method::Dual, "view_steps", {32, 64, 128, 256, 512});
  return out;
}

double psnrOrCap(double psnr) { return std::isfinite(psnr) ? psnr : 99.0; }

}  // namespace

int main(int argc, char** argv) {
  std::string csvPath;
  int runs = 3, width = 320, height = 180;
  bool presets = false;
  CommandLine options("haze-sweep");
  options.operand("OUT.csv", "the table to write, one row per volume, light and configuration", text(csvPath));
  options.value("--runs", "N", "median of N runs (default 3)", positive(runs));
  options.value("--width", "W", "image width in pixels (default 320)", positive(width));
  options.value("--height", "H", "image height in pixels (default 180)", positive(height));
  options.flag("--presets", "measure the draft, preview and final presets instead of the sweep", presets);
  if (std::optional<int> status = options.parseOrStatus(argc, argv)) return *status;
  const std::vector<VolumeCase> volumes = {
      {"dense smoke", "ImageEngine_cortex_smoke.vdb", 1.0},
      {"thin cloud", "TakebeUmi_py_stormscape_for_submission_output_cube_fluid_40_frame_0121.vdb", 20.0},
      {"sharp-edged torus", "Autodesk_arnold-usd_torus01.vdb", 0.2},
      {"dense smoke (sigma 0.5)", "ImageEngine_cortex_smoke.vdb", bench::kDenseSmokeDensityScale, true},
  };
  try {
    EglContext context;
    Renderer renderer;
    std::ofstream csv(csvPath);
    csv << "volume,light,method,map,parameter,value,map_size,coefficients,light_steps,view_steps,samples_per_lookup,"
           "view_step_voxels,map_ms,camera_ms,total_ms,relative_rmse,max_abs,psnr_8bit_db,reference_self_rmse\n";
    std::fprintf(stderr, "haze-sweep: %s, %dx%d, median of %d runs\n", context.info().renderer.c_str(), width, height,
                 runs);
    for (const VolumeCase& v : volumes) {
      Volume volume = loadVolume(std::string(HAZE_BENCH_DATA_DIR) + "/" + v.file);
      GpuVolume gpu = renderer.upload(volume);
      const auto [lo, hi] = volume.worldBounds();
      const glm::dvec3 centre = 0.5 * (lo + hi);
      const double halfDiagonal = 0.5 * glm::length(hi - lo);
      const double diagonalVoxels = 2 * halfDiagonal / volume.voxelWorld();  // the view step's unit
      // A sun from above and a point light skimming the box at the height of its centre.
      Light grazing;
      grazing.type = LightType::Point;
      grazing.position = centre + glm::dvec3(1.5 * halfDiagonal, 0.02 * halfDiagonal, 0.3 * halfDiagonal);
      grazing.intensity = 3 * 4 * halfDiagonal * halfDiagonal;
      std::vector<std::pair<const char*, Light>> lights = {{"sun", defaultLight()}, {"grazing point", grazing}};
      if (v.issueSun) lights = {{"issue-10 sun", bench::denseSmokeSun()}};
      for (const auto& [lightName, light] : lights) {
        Scene scene;
        scene.densityScale = v.densityScale;
        scene.lights = {light};
        if (v.issueSun) scene.camera = bench::denseSmokeCamera();
        scene.output.width = width;
        scene.output.height = height;
        PassTimes ignored;
        const auto [reference, selfError] = bench::convergedReference(renderer, gpu, scene);
        std::fprintf(stderr, "%s, %s: reference self-difference %.5f\n", v.name, lightName, selfError);
        for (const Config& c : presets ? presetConfigs() : configs()) {
          scene.method = c.method;
          scene.quality = c.quality;
          double mapMs = 0;
          LightMap map;
          std::vector<const LightMap*> maps;
          if (c.method == Method::Afm) {
            mapMs = bench::timePass(runs, "light_map_0", [&](PassTimes& t) { renderer.buildLightMap(gpu, scene, 0, t); });
            map = renderer.buildLightMap(gpu, scene, 0, ignored);
            maps = {&map};
          }
          double cameraMs = bench::timePass(runs, "camera", [&](PassTimes& t) { renderer.render(gpu, scene, maps, t); });
          Image image = renderer.render(gpu, scene, maps, ignored);
          const Quality& q = c.quality;
          char row[512];
          std::snprintf(row, sizeof row, "%s,%s,%s,%s,%s,%d,%d,%d,%d,%d,%d,%.3f,%.3f,%.3f,%.3f,%.6f,%.6f,%.3f,%.6f\n", v.name,
                        lightName, methodName(c.method), c.method == Method::Afm ? mapKindName(q.map) : "-",
                        c.parameter.c_str(), c.value, q.mapSize, q.coefficients, q.lightSteps, q.viewSteps,
                        c.method == Method::Afm ? q.samplesPerLookup : 1, diagonalVoxels / q.viewSteps, mapMs, cameraMs, mapMs + cameraMs,
                        relativeRmse(image, reference), maxAbsDifference(image, reference), psnrOrCap(psnr8bit(image, reference, 0)), selfError);
          csv << row << std::flush;
          std::fputs(row, stderr);
        }
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "haze-sweep: " << e.what() << "\n";
    return 1;
  }
}
