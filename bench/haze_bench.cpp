// haze-bench: per-pass timings of the renderer on one real volume, in one process, as ratios
// against the unlit march (the floor: the same view march with no light), with where a light
// lookup's time goes (RenderTuning::mapLookup's stand-ins); then the cost of 1 to 8 suns (and
// of 2 whose set changes every frame), what each leave-out saves at preview quality (the same
// render with the part switched off), and the view march's steps against samples per light
// lookup. Prints Markdown tables; docs/PERFORMANCE.md records its output. With --scene, only
// the map sizes of that scene instead, at each preset: each size's map build and camera pass,
// and its error.
//   haze-bench [--volume FILE] [--runs N] [--width W --height H] [--reference-steps N]
//              [--presets draft,preview,final] [--maps levels,slices,dct] [--presets-only]
//   haze-bench --scene SCENE.json --map-sizes 64,128,... [--presets ...] [--runs N] [--reference-steps N]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <iostream>
#include <iterator>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "command_line.h"
#include "egl_context.h"
#include "renderer.h"
#include "timing.h"

namespace {

using namespace haze;
using bench::timePass;

// The dense smoke scene (bench::denseSmokeCamera, denseSmokeSun) with `lights` suns that share
// its intensity, turned about the vertical axis by 360 / lights degrees each.
Scene denseSmoke(int width, int height, int lights = 1) {
  Scene scene;
  scene.densityScale = bench::kDenseSmokeDensityScale;
  scene.camera = bench::denseSmokeCamera();
  scene.lights.clear();
  for (int i = 0; i < lights; ++i) {
    Light sun = bench::denseSmokeSun();
    const double angle = 2 * M_PI * i / lights;
    const glm::dvec3 d = sun.direction;
    sun.direction = glm::dvec3(d.x * std::cos(angle) - d.z * std::sin(angle), d.y, d.x * std::sin(angle) + d.z * std::cos(angle));
    sun.intensity /= lights;
    scene.lights.push_back(sun);
  }
  scene.output.width = width;
  scene.output.height = height;
  return scene;
}

// The map sizes of `scene` (afm): per size, the median map build (every light's) and camera
// pass, timed in turns, and the error against the converged dual reference; then dual's
// camera pass and error at the scene's quality.
void mapSizeTable(const Renderer& renderer, const GpuVolume& gpu, Scene scene, const std::vector<int>& sizes, int runs,
                  int referenceSteps) {
  const bench::Reference reference = bench::convergedReference(renderer, gpu, scene, referenceSteps);
  Scene fitted = scene;
  renderer.fitMaps(gpu, fitted);
  std::printf("reference: dual, %d light and view steps; its relative RMSE against %d steps: %.5f\n", referenceSteps,
              2 * referenceSteps, reference.selfError);
  std::printf("the scene's map size: %d, its cube maps': %d\n\n", fitted.quality.mapSize, cubeFaceSize(fitted.quality));
  std::printf("| map_size | map build ms | x the first row's | camera ms | relative RMSE vs reference |\n"
              "|---|---:|---:|---:|---:|\n");
  Scene dual = scene;
  dual.method = Method::Dual;
  std::vector<Scene> scenes;
  std::vector<std::vector<LightMap>> built(sizes.size());
  std::vector<std::function<double()>> calls;
  auto mapsOf = [&built](std::size_t i) {
    std::vector<const LightMap*> maps;
    for (const LightMap& m : built[i]) maps.push_back(&m);
    return maps;
  };
  for (int size : sizes) {
    Scene s = scene;
    s.method = Method::Afm;
    s.quality.mapSize = size;
    s.quality.mapSizeGiven = true;
    renderer.fitMaps(gpu, s);
    scenes.push_back(s);
  }
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    calls.push_back([&, i] {
      double ms = 0;
      built[i].clear();
      for (int l = 0; l < int(scenes[i].lights.size()); ++l) {
        PassTimes times;
        built[i].push_back(renderer.buildLightMap(gpu, scenes[i], l, times));
        ms += times.total();
      }
      return ms;
    });
    calls.push_back([&, i] {
      return bench::passMs("camera", [&](PassTimes& t) { renderer.render(gpu, scenes[i], mapsOf(i), t); });
    });
  }
  calls.push_back([&] { return bench::passMs("camera", [&](PassTimes& t) { renderer.renderScene(gpu, dual, t); }); });
  const std::vector<double> ms = bench::timeInTurns(runs, calls);
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    PassTimes ignored;
    const double error = relativeRmse(renderer.render(gpu, scenes[i], mapsOf(i), ignored), reference.image);
    std::printf("| %d | %.1f | %.2f | %.1f | %.4f |\n", sizes[i], ms[2 * i], ms[2 * i] / ms[0], ms[2 * i + 1], error);
    std::fflush(stdout);
  }
  PassTimes ignored;
  std::printf("| dual | | | %.1f | %.4f |\n", ms.back(), relativeRmse(renderer.renderScene(gpu, dual, ignored), reference.image));
}

}  // namespace

int main(int argc, char** argv) {
  std::string file = HAZE_BENCH_VOLUME;
  int runs = 5, width = 640, height = 360, referenceSteps = 1024;
  std::vector<std::string> presets = {"draft", "preview", "final"};
  std::vector<MapKind> maps(std::begin(kMapKinds), std::end(kMapKinds));
  bool presetsOnly = false;
  CommandLine options("haze-bench");
  options.value("--volume", "FILE", "the volume (default tests/data/ImageEngine_cortex_smoke.vdb)", text(file));
  options.value("--runs", "N", "median of N runs (default 5)", positive(runs));
  options.value("--width", "W", "image width in pixels (default 640)", positive(width));
  options.value("--height", "H", "image height in pixels (default 360)", positive(height));
  options.value("--reference-steps", "N", "light and view steps of the dual reference (default 1024)",
                positive(referenceSteps));
  options.value("--presets", "LIST", "the quality presets of the first table, or of --scene's tables\n(default draft,preview,final)",
                [&presets](const std::string& v) { presets = bench::splitList(v); });
  options.value("--maps", "LIST", "the map representations of the first table (default levels,slices,dct)",
                [&maps](const std::string& v) {
                  maps.clear();
                  for (const std::string& name : bench::splitList(v)) {
                    const auto kind = mapKindFromName(name);
                    if (!kind) throw std::invalid_argument("unknown map '" + name + "' (levels, slices or dct)");
                    maps.push_back(*kind);
                  }
                });
  options.flag("--presets-only", "the first table only: no light counts, no leave-outs", presetsOnly);
  std::string sceneFile;
  std::vector<int> mapSizes;
  options.value("--scene", "SCENE.json", "only the map sizes of this scene at each preset (afm; its volume\nrelative to it)",
                text(sceneFile));
  options.value("--map-sizes", "LIST", "with --scene: the map sizes to measure, e.g. 128,256,512",
                [&mapSizes](const std::string& v) {
                  for (const std::string& item : bench::splitList(v)) mapSizes.push_back(std::stoi(item));
                });
  if (std::optional<int> status = options.parseOrStatus(argc, argv)) return *status;
  if (sceneFile.empty() != mapSizes.empty()) return options.fail("--scene and --map-sizes go together");
  try {
    EglContext context;
    Renderer renderer;
    if (!sceneFile.empty()) {
      Scene scene = parseSceneFile(sceneFile);
      GpuVolume gpu = renderer.upload(
          loadVolume(scene.volume, scene.grid, kDefaultMaxVolumeBytes, scene.emission ? scene.emission->grid : ""));
      std::printf("scene: %s, %dx%d pixels, median of %d runs\nGL: %s | %s\n", sceneFile.c_str(), scene.output.width,
                  scene.output.height, runs, context.info().renderer.c_str(), context.info().version.c_str());
      for (const std::string& preset : presets) {
        scene.quality = qualityPreset(preset);
        std::printf("\n%s:\n", preset.c_str());
        mapSizeTable(renderer, gpu, scene, mapSizes, runs, referenceSteps);
      }
      return 0;
    }
    Volume volume = loadVolume(file);
    GpuVolume gpu = renderer.upload(volume);
    Scene scene = denseSmoke(width, height);
    PassTimes ignored;
    const auto [reference, referenceError] = bench::convergedReference(renderer, gpu, scene, referenceSteps);

    std::printf("volume: %s (%dx%dx%d voxels), dense smoke scene, %dx%d pixels, median of %d runs\n", file.c_str(),
                volume.dims.x, volume.dims.y, volume.dims.z, width, height, runs);
    std::printf("GL: %s | %s | %s platform\n", context.info().renderer.c_str(), context.info().version.c_str(),
                context.info().platform.c_str());
    std::printf("reference: dual, %d light and view steps; its relative RMSE against %d steps: %.5f\n\n",
                referenceSteps, 2 * referenceSteps, referenceError);
    std::printf("| quality | pass | median ms | x unlit march | x dual camera | relative RMSE vs reference |\n");
    std::printf("|---|---|---:|---:|---:|---:|\n");
    for (const std::string& name : presets) {
      const char* preset = name.c_str();
      scene.quality = qualityPreset(preset);
      // Every pass of the preset's rows, timed in turns (bench::timeInTurns): the unlit march,
      // dual, afm (slices) with each stand-in for its map reads (where a lookup's time goes),
      // then each map's build and its camera pass with the map built.
      Scene unlit = scene, dual = scene, slices = scene;
      unlit.lights.clear();
      dual.method = Method::Dual;
      slices.method = Method::Afm;
      slices.quality.map = MapKind::Slices;
      const std::vector<std::pair<MapLookup, const char*>> standIns = {
          {MapLookup::Arithmetic, "afm, the light's arithmetic alone (no map fetch)"},
          {MapLookup::NearestFetch, "afm, the arithmetic and one unfiltered fetch of the slices"},
          {MapLookup::TrilinearFetch, "afm, the arithmetic and one trilinear fetch of the slices"},
          {MapLookup::KnotFetches, "afm, the arithmetic and the warp knots' two fetches"}};
      // Where llvmpipe places a program's machine code moves its time by up to half: two
      // compiled copies of the same unlit march measured 53 and 80 ms in one run
      // (docs/PERFORMANCE.md, fourteenth session), a stand-in 76 and 110 ms in two runs. So the
      // floor, each stand-in and afm's pass run in kCopies renderers, each compiling its own
      // copy, and their rows take the fastest copy.
      constexpr int kCopies = 3;
      std::vector<std::unique_ptr<Renderer>> standIn;  // kCopies a stand-in, one after another
      for (const auto& [lookup, label] : standIns)
        for (int c = 0; c < kCopies; ++c) {
          standIn.push_back(std::make_unique<Renderer>());
          standIn.back()->tuning.mapLookup = lookup;
          standIn.back()->tuning.refine = false;  // its images are wrong by design
        }
      const LightMap slicesMap = renderer.buildLightMap(gpu, slices, 0, ignored);
      std::vector<Scene> afm(maps.size(), scene);
      std::vector<LightMap> built;
      for (std::size_t k = 0; k < maps.size(); ++k) {
        afm[k].method = Method::Afm;
        afm[k].quality.map = maps[k];
        built.push_back(renderer.buildLightMap(gpu, afm[k], 0, ignored));
      }
      std::vector<std::unique_ptr<Renderer>> copies;  // besides `renderer`
      for (int c = 1; c < kCopies; ++c) copies.push_back(std::make_unique<Renderer>());
      auto copy = [&](int c) -> Renderer& { return c == 0 ? renderer : *copies[c - 1]; };
      std::vector<std::function<double()>> calls;
      for (int c = 0; c < kCopies; ++c)
        calls.push_back([&, c] { return bench::passMs("camera", [&](PassTimes& t) { copy(c).renderScene(gpu, unlit, t); }); });
      calls.push_back([&] { return bench::passMs("camera", [&](PassTimes& t) { renderer.renderScene(gpu, dual, t); }); });
      for (const auto& r : standIn)
        calls.push_back(
            [&] { return bench::passMs("camera", [&](PassTimes& t) { r->render(gpu, slices, {&slicesMap}, t); }); });
      const std::size_t firstMap = calls.size();
      for (std::size_t k = 0; k < maps.size(); ++k) {
        calls.push_back([&, k] { return bench::passMs("light_map_0", [&](PassTimes& t) { renderer.buildLightMap(gpu, afm[k], 0, t); }); });
        for (int c = 0; c < kCopies; ++c)
          calls.push_back(
              [&, k, c] { return bench::passMs("camera", [&](PassTimes& t) { copy(c).render(gpu, afm[k], {&built[k]}, t); }); });
      }
      const std::vector<double> ms = bench::timeInTurns(runs, calls);
      auto fastest = [&ms](std::size_t first) { return *std::min_element(ms.begin() + first, ms.begin() + first + kCopies); };
      auto eachCopy = [&ms](std::size_t first) {
        std::string text;
        for (int c = 0; c < kCopies; ++c) text += (c ? " / " : "") + std::to_string(int(std::lround(ms[first + c])));
        return text;
      };
      const double floorMs = fastest(0), dualMs = ms[kCopies];
      const Quality& q = scene.quality;
      std::printf("| %s (map %d, %d values, %d light / %d view steps, %d a lookup) | unlit march (fastest copy of %s) | %.1f | 1.00 | %.2f | |\n",
                  preset, q.mapSize, q.coefficients, q.lightSteps, q.viewSteps, q.samplesPerLookup, eachCopy(0).c_str(),
                  floorMs, floorMs / dualMs);
      for (std::size_t k = 0; k < standIns.size(); ++k) {
        const std::size_t at = kCopies + 1 + kCopies * k;
        std::printf("| %s | %s (fastest copy of %s) | %.1f | %.2f | %.2f | |\n", preset, standIns[k].second,
                    eachCopy(at).c_str(), fastest(at), fastest(at) / floorMs, fastest(at) / dualMs);
      }
      for (std::size_t k = 0; k < maps.size(); ++k) {
        const char* name = mapKindName(maps[k]);
        const std::size_t at = firstMap + (1 + kCopies) * k;
        const double mapMs = ms[at], afmMs = fastest(at + 1);
        const double afmError = relativeRmse(renderer.render(gpu, afm[k], {&built[k]}, ignored), reference);
        std::printf("| %s | afm %s map build | %.1f | %.2f | %.2f | |\n", preset, name, mapMs, mapMs / floorMs,
                    mapMs / dualMs);
        std::printf("| %s | afm %s render, map built (fastest copy of %s) | %.1f | %.2f | %.2f | %.4f |\n", preset, name,
                    eachCopy(at + 1).c_str(), afmMs, afmMs / floorMs, afmMs / dualMs, afmError);
      }
      std::printf("| %s | dual render | %.1f | %.2f | 1.00 | %.4f |\n", preset, dualMs, dualMs / floorMs,
                  relativeRmse(renderer.renderScene(gpu, dual, ignored), reference));
      std::fflush(stdout);
    }

    if (presetsOnly) return 0;

    // Cost against the number of lights: suns spread around the vertical axis, preview.
    std::printf("\n| suns | afm camera ms (maps built) | x 1 sun | dual camera ms | x 1 sun |\n|---:|---:|---:|---:|---:|\n");
    double afmOne = 0, dualOne = 0;
    for (int lights : {1, 2, 4, 8}) {
      Scene many = denseSmoke(width, height, lights);
      std::vector<LightMap> maps;
      std::vector<const LightMap*> pointers;
      for (int i = 0; i < lights; ++i) maps.push_back(renderer.buildLightMap(gpu, many, i, ignored));
      for (const LightMap& m : maps) pointers.push_back(&m);
      double afmMs = timePass(runs, "camera", [&](PassTimes& t) { renderer.render(gpu, many, pointers, t); });
      many.method = Method::Dual;
      double dualMs = timePass(runs, "camera", [&](PassTimes& t) { renderer.renderScene(gpu, many, t); });
      if (lights == 1) afmOne = afmMs, dualOne = dualMs;
      std::printf("| %d | %.1f | %.2f | %.1f | %.2f |\n", lights, afmMs, afmMs / afmOne, dualMs, dualMs / dualOne);
      std::fflush(stdout);
    }
    // Two suns, the second turned to and fro every frame (both of its maps built): each frame
    // copies the maps into the camera pass's stack again, into the storage the last one kept.
    {
      Scene pair = denseSmoke(width, height, 2), turned = pair;
      const glm::dvec3 d = pair.lights[1].direction;
      turned.lights[1].direction = glm::normalize(glm::dvec3(-d.z, d.y, d.x));
      const LightMap first = renderer.buildLightMap(gpu, pair, 0, ignored), second = renderer.buildLightMap(gpu, pair, 1, ignored),
                     secondTurned = renderer.buildLightMap(gpu, turned, 1, ignored);
      const double frameMs = 0.5 * timePass(runs, "camera", [&](PassTimes& t) {
                               renderer.render(gpu, pair, {&first, &second}, t);
                               renderer.render(gpu, turned, {&first, &secondTurned}, t);
                             });
      std::printf("| 2, the second turned every frame | %.1f | %.2f | | |\n", frameMs, frameMs / afmOne);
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
                "%llu empty-block jumps, %llu early stops, %llu refined\n\n",
                (unsigned long long)march.rays, (unsigned long long)march.missedBox, (unsigned long long)march.samples,
                (unsigned long long)march.emptySkips, (unsigned long long)march.earlyStops,
                (unsigned long long)march.refinedRays);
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
    full.tuning = RenderTuning{};
    full.tuning.refine = false;  // its readback of the image and bounds, and the pixels it refines
    offMs = cameraMs(full, scene, map);
    std::printf("| refining pass (%llu pixels refined) | camera | %.1f | %.1f | %.2fx |\n",
                (unsigned long long)march.refinedRays, offMs, onMs, onMs / offMs);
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

    // The view march at preview's map and light steps: view steps against samples per light
    // lookup (afm; dual marches toward the light at every sample), and steps that adapt to
    // the extinction (RenderTuning::viewStepOpticalDepth).
    struct ViewMarch {
      int steps, samplesPerLookup;
      double opticalDepth;
    };
    const std::vector<ViewMarch> marches = {{192, 1, 0}, {288, 2, 0}, {384, 2, 0}, {384, 1, 0}, {576, 3, 0},
                                            {768, 2, 0}, {384, 2, 1.0}, {384, 2, 0.5}};
    std::printf("\n| view steps, samples per lookup | afm camera ms | x unlit march (same steps) | afm error | dual camera ms | dual error | samples a ray (afm) |\n"
                "|---|---:|---:|---:|---:|---:|---:|\n");
    // Timed in turns, afm, dual and the unlit march (same steps) of every row a round, so the
    // VM's drift slows them alike.
    std::vector<std::unique_ptr<Renderer>> tuned;
    std::vector<Scene> afmScenes, dualScenes, unlitScenes;
    std::vector<std::function<double()>> calls;
    for (const ViewMarch& m : marches) {
      tuned.push_back(std::make_unique<Renderer>());
      tuned.back()->tuning.viewStepOpticalDepth = m.opticalDepth;
      Scene s = scene;
      s.quality.viewSteps = m.steps;
      s.quality.samplesPerLookup = m.samplesPerLookup;
      afmScenes.push_back(s);
      s.method = Method::Dual;
      dualScenes.push_back(s);
      s.method = Method::Afm;
      s.lights.clear();
      unlitScenes.push_back(s);
    }
    for (std::size_t i = 0; i < marches.size(); ++i) {
      const Renderer& r = *tuned[i];
      calls.push_back([&, i] { return bench::passMs("camera", [&](PassTimes& t) { r.render(gpu, afmScenes[i], {&map}, t); }); });
      calls.push_back([&, i] { return bench::passMs("camera", [&](PassTimes& t) { r.renderScene(gpu, dualScenes[i], t); }); });
      calls.push_back([&, i] { return bench::passMs("camera", [&](PassTimes& t) { r.renderScene(gpu, unlitScenes[i], t); }); });
    }
    const std::vector<double> ms = bench::timeInTurns(runs, calls);
    for (std::size_t i = 0; i < marches.size(); ++i) {
      const ViewMarch& m = marches[i];
      PassTimes afmTimes;
      const double afmError = relativeRmse(tuned[i]->render(gpu, afmScenes[i], {&map}, afmTimes), reference);
      const double dualError = relativeRmse(tuned[i]->renderScene(gpu, dualScenes[i], ignored), reference);
      std::string name = std::to_string(m.steps) + ", " + std::to_string(m.samplesPerLookup) +
                         (m.opticalDepth > 0 ? ", optical depth <= " + std::to_string(m.opticalDepth).substr(0, 3) : "");
      const double afmMs = ms[3 * i], dualMs = ms[3 * i + 1], unlitMs = ms[3 * i + 2];
      std::printf("| %s | %.1f | %.2f | %.4f | %.1f | %.4f | %.1f |\n", name.c_str(), afmMs, afmMs / unlitMs, afmError,
                  dualMs, dualError, double(afmTimes.march.samples) / double(afmTimes.march.rays));
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "haze-bench: " << e.what() << "\n";
    return 1;
  }
}
