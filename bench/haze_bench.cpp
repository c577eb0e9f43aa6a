// haze-bench: per-pass timings of the renderer on one real volume, in one process, as ratios
// against the unlit march (the floor: the same view march with no light), then what each
// leave-out saves at preview quality (the same render with the part switched off). Prints
// Markdown tables; docs/PERFORMANCE.md records its output.
//   haze-bench [--volume FILE] [--runs N] [--width W --height H]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "egl_context.h"
#include "renderer.h"
#include "timing.h"

namespace {

using namespace haze;
using bench::timePass;

}  // namespace

int main(int argc, char** argv) {
  std::string file = HAZE_BENCH_VOLUME;
  int runs = 5, width = 640, height = 360;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string arg = argv[i];
    if (arg == "--volume") file = argv[i + 1];
    else if (arg == "--runs") runs = std::stoi(argv[i + 1]);
    else if (arg == "--width") width = std::stoi(argv[i + 1]);
    else if (arg == "--height") height = std::stoi(argv[i + 1]);
    else { std::cerr << "haze-bench: unknown option " << arg << "\n"; return 2; }
  }
  try {
    EglContext context;
    Renderer renderer;
    Volume volume = loadVolume(file);
    GpuVolume gpu = renderer.upload(volume);

    Scene scene;
    scene.lights = {defaultLight()};
    scene.output.width = width;
    scene.output.height = height;

    PassTimes ignored;
    const auto [reference, referenceError] = bench::convergedReference(renderer, gpu, scene);

    std::printf("volume: %s (%dx%dx%d voxels), %dx%d pixels, median of %d runs\n", file.c_str(), volume.dims.x,
                volume.dims.y, volume.dims.z, width, height, runs);
    std::printf("GL: %s | %s | %s platform\n", context.info().renderer.c_str(), context.info().version.c_str(),
                context.info().platform.c_str());
    std::printf("reference: dual, 1024 light and view steps; its relative RMSE against 2048 steps: %.5f\n\n",
                referenceError);
    std::printf("| quality | pass | median ms | x unlit march | relative RMSE vs reference |\n");
    std::printf("|---|---|---:|---:|---:|\n");
    for (const char* preset : {"draft", "preview", "final"}) {
      scene.quality = qualityPreset(preset);
      Scene unlit = scene;
      unlit.lights.clear();
      double floorMs = timePass(runs, "camera", [&](PassTimes& t) { renderer.renderScene(gpu, unlit, t); });

      scene.method = Method::Afm;
      double mapMs = timePass(runs, "light_map_0", [&](PassTimes& t) { renderer.buildLightMap(gpu, scene, 0, t); });
      LightMap map = renderer.buildLightMap(gpu, scene, 0, ignored);
      double afmMs = timePass(runs, "camera", [&](PassTimes& t) { renderer.render(gpu, scene, {&map}, t); });
      double afmError = relativeRmse(renderer.render(gpu, scene, {&map}, ignored), reference);

      scene.method = Method::Dual;
      double dualMs = timePass(runs, "camera", [&](PassTimes& t) { renderer.renderScene(gpu, scene, t); });
      double dualError = relativeRmse(renderer.renderScene(gpu, scene, ignored), reference);

      const Quality& q = scene.quality;
      std::printf("| %s (map %d, %d coeffs, %d light / %d view steps) | unlit march | %.1f | 1.00 | |\n", preset,
                  q.mapSize, q.coefficients, q.lightSteps, q.viewSteps, floorMs);
      std::printf("| %s | afm map build | %.1f | %.2f | |\n", preset, mapMs, mapMs / floorMs);
      std::printf("| %s | afm render, map built | %.1f | %.2f | %.4f |\n", preset, afmMs, afmMs / floorMs, afmError);
      std::printf("| %s | dual render | %.1f | %.2f | %.4f |\n", preset, dualMs, dualMs / floorMs, dualError);
      std::fflush(stdout);
    }

    // What each leave-out saves: the same preview render with it and without it.
    scene.quality = qualityPreset("preview");
    scene.method = Method::Afm;
    LightMap map = renderer.buildLightMap(gpu, scene, 0, ignored);
    auto cameraMs = [&](const Renderer& r, const Scene& s, const LightMap& m) {
      return timePass(runs, "camera", [&](PassTimes& t) { r.render(gpu, s, {&m}, t); });
    };
    PassTimes counts;
    renderer.render(gpu, scene, {&map}, counts);
    const MarchCounts& march = counts.march;
    std::printf("\npreview, afm with its map built: %llu rays, %llu miss the box, %llu view steps sampled, "
                "%llu empty-block jumps, %llu early stops\n\n",
                (unsigned long long)march.rays, (unsigned long long)march.missedBox, (unsigned long long)march.samples,
                (unsigned long long)march.emptySkips, (unsigned long long)march.earlyStops);
    std::printf("| leave-out | pass | median ms, left out | median ms, run | saving |\n|---|---|---:|---:|---:|\n");
    double onMs = cameraMs(renderer, scene, map);
    Renderer full;
    full.tuning.skipEmpty = false;
    double offMs = cameraMs(full, scene, map);
    std::printf("| empty-space skip | camera | %.1f | %.1f | %.2fx |\n", onMs, offMs, offMs / onMs);
    full.tuning = RenderTuning{};
    full.tuning.earlyStop = false;
    offMs = cameraMs(full, scene, map);
    std::printf("| early stop (view T < 1e-4) | camera | %.1f | %.1f | %.2fx |\n", onMs, offMs, offMs / onMs);
    double mapMs = timePass(runs, "light_map_0", [&](PassTimes& t) { renderer.buildLightMap(gpu, scene, 0, t); });
    std::printf("| cached map (same light) | light map + camera | %.1f | %.1f | %.2fx |\n", onMs, mapMs + onMs,
                (mapMs + onMs) / onMs);
    Scene floorScene = scene;
    Solid floor;
    floor.type = SolidType::Plane;
    floor.a = glm::dvec3(0, volume.worldBounds().first.y, 0);
    floor.b = {0, 1, 0};
    floorScene.solids = {floor};
    double shadowMs = timePass(runs, "shadow_map_0", [&](PassTimes& t) { renderer.buildLightMap(gpu, floorScene, 0, t); });
    LightMap floorMap = renderer.buildLightMap(gpu, floorScene, 0, ignored);
    double floorMs = cameraMs(renderer, floorScene, floorMap);
    std::printf("| no solids (a floor plane added) | shadow map + camera | %.1f | %.1f | %.2fx |\n", onMs,
                shadowMs + floorMs, (shadowMs + floorMs) / onMs);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "haze-bench: " << e.what() << "\n";
    return 1;
  }
}
