// haze-render: renders one scene file locally to PNG or EXR, no server.
// Exit codes: 0 rendered; 1 no GPU/GL or an internal failure; 2 bad usage, scene or volume.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>

#include <nlohmann/json.hpp>

#include "command_line.h"
#include "egl_context.h"
#include "error.h"
#include "image_metrics.h"
#include "level_of_detail.h"
#include "renderer.h"

int main(int argc, char** argv) {
  std::string sceneFile, outFile;
  bool stats = false, compareDual = false;
  std::uint64_t gpuVolumeBytes = haze::kDefaultGpuVolumeBytes;
  haze::CommandLine options("haze-render");
  options.operand("SCENE.json", "the scene (docs/SCENE.md); a relative volume path is relative to it",
                  haze::text(sceneFile));
  options.value("-o", "OUT", "the image: OUT.png (8-bit sRGB) or OUT.exr (linear), by its extension",
                haze::text(outFile));
  options.flag("--stats", "print one JSON object to standard output: method, passes with milliseconds,\n"
                          "map parameters, what the march did, image size", stats);
  options.flag("--compare-dual", "with --stats: add the image's error against method dual at the same quality",
               compareDual);
  options.value("--gpu-volume-mb", "MB",
                "GPU memory the volume may take (default " + std::to_string(haze::kDefaultGpuVolumeBytes >> 20) +
                    "); a volume over it\nrenders at a coarser level of detail",
                haze::positive(gpuVolumeBytes, 1ull << 20), "HAZE_GPU_VOLUME_MB");
  options.notes("exit status: 0 rendered; 1 no usable GPU/GL or an internal failure; 2 bad usage, scene or volume.\n"
                "HAZE_EGL_PLATFORM=device|surfaceless forces an EGL platform.\n");
  if (std::optional<int> status = options.parseOrStatus(argc, argv)) return *status;
  if (outFile.empty()) return options.fail("missing -o OUT");
  if (compareDual && !stats) return options.fail("--compare-dual: needs --stats");
  const std::filesystem::path scenePath = sceneFile, outPath = outFile;
  std::string extension = outPath.extension().string();
  if (extension != ".png" && extension != ".exr") {
    std::cerr << "haze-render: " << outPath.string() << ": the output must end in .png or .exr\n";
    return 2;
  }

  try {
    haze::Scene scene = haze::parseSceneFile(scenePath);
    scene.output.format = extension.substr(1);

    haze::Stopwatch loadClock;
    haze::Volume volume = haze::loadVolume(scene.volume, scene.grid, haze::kDefaultMaxVolumeBytes,
                                           scene.emission ? scene.emission->grid : "");
    double loadMs = loadClock.ms();
    for (const auto& warning : volume.warnings) std::cerr << "haze-render: warning: " << warning << "\n";
    // The level of detail: chosen on level 0's box, which also frames a scene without a camera.
    const haze::VolumeShape shape = haze::shapeOf(volume);
    scene.camera = haze::sceneCamera(scene, shape);
    haze::Stopwatch lodClock;
    haze::Volume base = haze::coarsenTo(std::move(volume), 0, gpuVolumeBytes);  // the finest that fits
    const haze::LevelPlan plan = haze::planLevels(shape, scene, base.level);
    std::map<int, haze::Volume> levels = haze::coarsenLevels(std::move(base), plan.levels, gpuVolumeBytes);
    double lodMs = lodClock.ms();
    const haze::Volume& viewed = levels.at(plan.view);

    haze::EglContext context;
    haze::Renderer renderer;
    haze::PassTimes times;
    times.add("load", loadMs);
    if (*plan.levels.rbegin() > 0) times.add("lod", lodMs);
    haze::Stopwatch uploadClock;
    std::map<int, haze::GpuVolume> resident;
    for (const auto& [level, cpu] : levels) resident.emplace(level, renderer.upload(cpu));
    times.add("upload", uploadClock.ms());
    const haze::GpuVolume& gpuVolume = resident.at(plan.view);
    std::vector<const haze::GpuVolume*> mapVolumes;
    for (int level : plan.maps) mapVolumes.push_back(&resident.at(level));
    renderer.fitMaps(gpuVolume, scene);  // before --stats reports the quality
    haze::Image image = renderer.renderScene(gpuVolume, scene, times, mapVolumes);
    haze::Stopwatch encodeClock;
    haze::writeFile(outPath, haze::encodeImage(image, scene.output));
    times.add("encode", encodeClock.ms());

    if (stats) {
      nlohmann::ordered_json passes;
      for (const auto& [name, ms] : times.ms) passes[name] = std::round(ms * 1000) / 1000;
      const haze::Quality& q = scene.quality;
      nlohmann::ordered_json out = {
          {"method", haze::methodName(scene.method)},
          {"passes", passes},
          {"total_ms", std::round(times.total() * 1000) / 1000},
          {"quality", {{"preset", q.preset}, {"map_size", q.mapSize}, {"cube_map_size", haze::cubeFaceSize(q)},
                       {"coefficients", q.coefficients},
                       {"map", haze::mapKindName(q.map)}, {"light_steps", q.lightSteps}, {"view_steps", q.viewSteps},
                       {"samples_per_lookup", q.samplesPerLookup}}},
          {"emission", scene.emission ? nlohmann::ordered_json{{"grid", scene.emission->grid},
                                                                {"mode", scene.emission->mode == haze::EmissionMode::Color
                                                                             ? "color" : "blackbody"}}
                                      : nlohmann::ordered_json(nullptr)},
          {"march", {{"rays", times.march.rays}, {"missed_box", times.march.missedBox},
                     {"samples", times.march.samples}, {"empty_skips", times.march.emptySkips},
                     {"early_stops", times.march.earlyStops}, {"surfaces", times.march.surfaces},
                     {"refined_rays", times.march.refinedRays}}},
          {"image", {{"width", image.width}, {"height", image.height}, {"format", scene.output.format}}},
          {"volume", {{"grid", viewed.gridName},
                      {"level", viewed.level},
                      {"map_levels", plan.maps},
                      {"voxel_world", viewed.voxelWorld()},
                      {"layout", gpuVolume.sparse ? "sparse" : "dense"},
                      {"brick_bytes", viewed.bytes()},
                      {"gpu_bytes", gpuVolume.bytes},
                      {"dims", {viewed.dims.x, viewed.dims.y, viewed.dims.z}},
                      {"active_voxels", viewed.activeVoxels},
                      {"max_density", viewed.maxDensity},
                      {"max_emission", viewed.maxEmission}}},
          {"gpu", {{"platform", context.info().platform}, {"renderer", context.info().renderer},
                   {"version", context.info().version}}},
      };
      if (compareDual) {
        haze::Scene dual = scene;
        dual.method = haze::Method::Dual;
        haze::PassTimes dualTimes;
        haze::Image reference = renderer.renderScene(gpuVolume, dual, dualTimes);  // marches the view's level
        double psnr = haze::psnr8bit(image, reference, scene.output.exposure);
        out["compare_dual"] = {{"relative_rmse", haze::relativeRmse(image, reference)},
                               {"max_abs", haze::maxAbsDifference(image, reference)},
                               {"psnr_8bit_db", std::isfinite(psnr) ? nlohmann::json(psnr) : nlohmann::json("inf")},
                               {"dual_ms", std::round(dualTimes.total() * 1000) / 1000}};
      }
      std::cout << out.dump() << "\n";
    }
    return 0;
  } catch (const haze::Error& e) {
    std::cerr << "haze-render: " << e.what() << "\n";
    bool badInput = e.code() != haze::ErrorCode::GpuUnavailable && e.code() != haze::ErrorCode::Internal;
    return badInput ? 2 : 1;
  } catch (const std::exception& e) {
    std::cerr << "haze-render: internal error: " << e.what() << "\n";
    return 1;
  }
}
