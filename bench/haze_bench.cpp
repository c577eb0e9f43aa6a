// haze-bench: per-pass timings of the renderer on one real volume, in one process, as ratios
// against the unlit march (the floor: the same view march with no light). Prints a Markdown
// table; docs/PERFORMANCE.md records its output.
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
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "haze-bench: " << e.what() << "\n";
    return 1;
  }
}
