// haze-stability: the AFM variants of docs/STABILITY.md on the stiff cases. For each case and
// each way of building the map (the function fitted, the cut, the window) it renders at one
// quality and writes a CSV row: the image's error against a converged reference (dual at 1024
// light and view steps), invalid pixels, and the map's behaviour along its light rays
// (analyseLightMap: range violations before clamping, rises of the transmittance). Dual at
// the same quality is in the table as the baseline. Times are medians of --runs (3) runs.
//   haze-stability OUT.csv [--preset NAME] [--width W --height H] [--runs N] [--case NAME]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "command_line.h"
#include "egl_context.h"
#include "renderer.h"
#include "timing.h"

namespace {

using namespace haze;

struct Case {
  std::string name;
  Volume volume;
  Scene scene;
};

struct Variant {
  const char* name;
  MapVariant map;
};

// An n^3 cube of h-sized voxels with the density `value(i)`, padded by one empty voxel as the
// loader pads (see Volume).
Volume proceduralCube(int n, double h, const std::function<float(glm::ivec3)>& value) {
  Volume v;
  v.file = "procedural";
  v.indexMin = glm::ivec3(-1);
  v.dims = glm::ivec3(n + 2);
  v.worldFromIndex = glm::scale(glm::dmat4(1.0), glm::dvec3(h));
  v.density = BrickGrid(v.dims);
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        float d = value({x, y, z});
        if (d != 0) v.density.ref({x + 1, y + 1, z + 1}) = d;
        v.maxDensity = std::max(v.maxDensity, d);
        ++v.activeVoxels;
      }
  return v;
}

std::vector<Case> cases(const std::string& dataDir) {
  std::vector<Case> out;
  Light along;
  along.direction = {1, 0, 0};
  {
    // Optical depth 50 across the first tenth of the light's path, then a soft tail.
    Case c{"density step", proceduralCube(40, 1.0 / 40, [](glm::ivec3 i) { return i.x < 4 ? 500.0f : 0.5f; }), {}};
    c.scene.lights = {along};
    Camera camera;
    camera.position = {-1.5, 0.5, 2.5};
    camera.forward = glm::normalize(glm::dvec3(0.5) - camera.position);
    camera.fovYDeg = 35;
    c.scene.camera = camera;
    out.push_back(std::move(c));
  }
  out.push_back({"dense smoke", loadVolume(dataDir + "/ImageEngine_cortex_smoke.vdb"), {}});
  {
    // Not stiff: what each variant costs where the plain series is already good.
    Case c{"thin cloud", loadVolume(dataDir + "/TakebeUmi_py_stormscape_for_submission_output_cube_fluid_40_frame_0121.vdb"), {}};
    c.scene.densityScale = 20;
    out.push_back(std::move(c));
  }
  {
    Case c{"sharp-edged torus", loadVolume(dataDir + "/Autodesk_arnold-usd_torus01.vdb"), {}};
    c.scene.densityScale = 1;
    out.push_back(std::move(c));
  }
  {
    Case c{"density 1e5 values 1e3",
           proceduralCube(16, 1.0 / 16, [](glm::ivec3 i) { return (i.x + i.y + i.z) % 3 == 0 ? 1000.0f : 0.5f; }), {}};
    c.scene.densityScale = 1e5;
    out.push_back(std::move(c));
  }
  {
    Case c{"grazing light", proceduralCube(16, 1.0 / 16, [](glm::ivec3) { return 1.0f; }), {}};
    c.scene.densityScale = 3;
    c.scene.lights = {along};  // exactly parallel to four faces
    out.push_back(std::move(c));
  }
  {
    Case c{"point light inside", loadVolume(dataDir + "/ImageEngine_cortex_smoke.vdb"), {}};
    const auto [lo, hi] = c.volume.worldBounds();
    Light point;
    point.type = LightType::Point;
    point.position = 0.5 * (lo + hi);
    point.intensity = 0.5 * glm::length(hi - lo) * glm::length(hi - lo);
    c.scene.lights = {point};
    out.push_back(std::move(c));
  }
  return out;
}

std::vector<Variant> variants() {
  auto v = [](MapBasis basis, bool cut, bool warp, MapWindow window, double tolerance = 0.01) {
    MapVariant m;
    m.basis = basis;
    m.cut = cut;
    m.warp = warp;
    m.window = window;
    m.riseTolerance = tolerance;
    return m;
  };
  using B = MapBasis;
  using W = MapWindow;
  return {
      {"T to Kout", v(B::Transmittance, false, false, W::None)},
      {"tau to Kout", v(B::OpticalDepth, false, false, W::None)},
      {"tau cut", v(B::OpticalDepth, true, false, W::None)},
      {"tau cut Lanczos", v(B::OpticalDepth, true, false, W::Lanczos)},
      {"tau cut adaptive(0.01)", v(B::OpticalDepth, true, false, W::Adaptive, 0.01)},
      {"tau cut warp", v(B::OpticalDepth, true, true, W::None)},
      {"tau cut warp adaptive(0.01)", v(B::OpticalDepth, true, true, W::Adaptive, 0.01)},
      {"tau cut warp adaptive(0.03) [default]", v(B::OpticalDepth, true, true, W::Adaptive, 0.03)},
  };
}

}  // namespace

int main(int argc, char** argv) {
  std::string csvPath, preset = "preview", only;
  int width = 160, height = 90, runs = 3;
  CommandLine options("haze-stability");
  options.operand("OUT.csv", "the table to write, one row per case, method and variant", text(csvPath));
  options.value("--preset", "NAME", "the quality preset (default preview)", text(preset));
  options.value("--width", "W", "image width in pixels (default 160)", positive(width));
  options.value("--height", "H", "image height in pixels (default 90)", positive(height));
  options.value("--runs", "N", "median of N runs (default 3)", positive(runs));
  options.value("--case", "NAME", "only the case of this name (default: all)", text(only));
  if (std::optional<int> status = options.parseOrStatus(argc, argv)) return *status;
  try {
    qualityPreset(preset, "--preset");
  } catch (const std::exception& e) {
    std::cerr << "haze-stability: " << e.what() << "\n";
    return 2;
  }
  try {
    std::vector<Case> all = cases(HAZE_BENCH_DATA_DIR);
    if (!only.empty() && std::none_of(all.begin(), all.end(), [&](const Case& c) { return c.name == only; })) {
      std::string names;
      for (const Case& c : all) names += (names.empty() ? "'" : ", '") + c.name + "'";
      std::cerr << "haze-stability: --case: no case named '" << only << "' (the cases: " << names << ")\n";
      return 2;
    }
    EglContext context;
    Renderer renderer;
    std::ofstream csv(csvPath);
    csv << "case,method,variant,preset,relative_rmse,max_abs,invalid_pixels,map_rays,range_violation_fraction,"
           "max_rise,mean_rise,map_ms,camera_ms,reference_self_rmse\n";
    std::fprintf(stderr, "haze-stability: %s, %dx%d, preset %s\n", context.info().renderer.c_str(), width, height,
                 preset.c_str());
    for (Case& c : all) {
      if (!only.empty() && c.name != only) continue;
      GpuVolume gpu = renderer.upload(c.volume);
      Scene scene = c.scene;
      scene.output.width = width;
      scene.output.height = height;
      const auto [reference, selfError] = bench::convergedReference(renderer, gpu, scene);
      scene.quality = qualityPreset(preset);
      auto row = [&](const char* method, const char* variant, const Image& image, const MapReport& report,
                     double mapMs, double cameraMs) {
        char line[512];
        double violations = report.samples ? double(report.rangeViolations) / double(report.samples) : 0.0;
        std::snprintf(line, sizeof line, "%s,%s,%s,%s,%.6f,%.6f,%d,%llu,%.6f,%.6f,%.6f,%.2f,%.2f,%.6f\n",
                      c.name.c_str(), method, variant, preset.c_str(), relativeRmse(image, reference),
                      maxAbsDifference(image, reference), invalidPixels(image), (unsigned long long)report.rays,
                      violations, report.maxRise, report.meanRise, mapMs, cameraMs, selfError);
        csv << line << std::flush;
        std::fputs(line, stderr);
      };
      PassTimes ignored;
      scene.method = Method::Dual;
      double dualMs = bench::timePass(runs, "camera", [&](PassTimes& t) { renderer.render(gpu, scene, {}, t); });
      row("dual", "", renderer.render(gpu, scene, {}, ignored), MapReport{}, 0, dualMs);
      scene.method = Method::Afm;
      for (const Variant& v : variants()) {
        renderer.tuning.map = v.map;
        double mapMs = bench::timePass(runs, "light_map_0", [&](PassTimes& t) { renderer.buildLightMap(gpu, scene, 0, t); });
        LightMap map = renderer.buildLightMap(gpu, scene, 0, ignored);
        double cameraMs = bench::timePass(runs, "camera", [&](PassTimes& t) { renderer.render(gpu, scene, {&map}, t); });
        row("afm", v.name, renderer.render(gpu, scene, {&map}, ignored), analyseLightMap(map), mapMs, cameraMs);
      }
      renderer.tuning = RenderTuning{};
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "haze-stability: " << e.what() << "\n";
    return 1;
  }
}
