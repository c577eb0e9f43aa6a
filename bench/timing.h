// Timing helpers shared by the benchmarks: medians of per-pass milliseconds.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "image_metrics.h"
#include "renderer.h"

namespace haze::bench {

inline double median(std::vector<double> values) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

// "a,b,c" -> {"a", "b", "c"}: list-valued options.
inline std::vector<std::string> splitList(const std::string& text) {
  std::vector<std::string> items;
  std::size_t start = 0;
  for (std::size_t comma; (comma = text.find(',', start)) != std::string::npos; start = comma + 1)
    items.push_back(text.substr(start, comma - start));
  items.push_back(text.substr(start));
  return items;
}

// The milliseconds `pass` took in one call of render(times) (0 when it did not run).
template <typename Render>
double passMs(const std::string& pass, Render&& render) {
  PassTimes times;
  render(times);
  double sum = 0;
  for (const auto& [name, ms] : times.ms)
    if (name == pass) sum += ms;
  return sum;
}

// Median milliseconds of several timed calls (each returns its pass's milliseconds), taken in
// turns: one call of each a round, `runs` rounds after a warm-up round. A VM whose speed
// drifts then slows them all alike, so the ratios between them hold where back-to-back
// medians of one pass at a time would not. Each round starts one call further on, so no call
// always follows the same one (one run's unlit march measured 1.6x its usual time, always
// timed right after the DCT pass, 2026-12-21; not isolated).
inline std::vector<double> timeInTurns(int runs, const std::vector<std::function<double()>>& calls) {
  const std::size_t n = calls.size();
  std::vector<std::vector<double>> samples(n);
  for (int round = 0; round <= runs; ++round)
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = (k + std::size_t(round)) % n;
      const double ms = calls[i]();
      if (round > 0) samples[i].push_back(ms);
    }
  std::vector<double> medians;
  for (const std::vector<double>& s : samples) medians.push_back(median(s));
  return medians;
}

// Median milliseconds of `pass` over `runs` calls of render(times), after one warm-up call
// (llvmpipe compiles a program at its first dispatch). 0 when the pass never ran.
template <typename Render>
double timePass(int runs, const std::string& pass, Render&& render) {
  return timeInTurns(runs, {[&] { return passMs(pass, render); }})[0];
}

// The dense smoke scene of docs/PERFORMANCE.md (issue 10), on ImageEngine_cortex_smoke.vdb:
// sigma_t = 0.5 density, its camera and its sun.
inline Camera denseSmokeCamera() {
  Camera camera;
  camera.position = {70, 45, 70};
  camera.forward = glm::normalize(glm::dvec3(-7, 40, 0) - camera.position);
  camera.up = glm::normalize(glm::cross(glm::cross(camera.forward, glm::dvec3(0, 1, 0)), camera.forward));
  camera.fovYDeg = 45;
  return camera;
}
inline Light denseSmokeSun() {  // travelling along (0.3, -1, -0.4), intensity 4 pi
  Light sun;
  sun.direction = glm::normalize(glm::dvec3(0.3, -1, -0.4));
  sun.intensity = 4 * M_PI;
  return sun;
}
inline constexpr double kDenseSmokeDensityScale = 0.5;

struct Reference {
  Image image;
  double selfError;  // relative RMSE against the same render at twice the steps
};

// The converged reference of `scene`: dual at `steps` (1024) light and view steps, with its
// own difference from twice the steps as the evidence that it has converged.
inline Reference convergedReference(const Renderer& renderer, const GpuVolume& volume, Scene scene, int steps = 1024) {
  PassTimes ignored;
  scene.method = Method::Dual;
  scene.quality.lightSteps = scene.quality.viewSteps = steps;
  Image image = renderer.renderScene(volume, scene, ignored);
  scene.quality.lightSteps = scene.quality.viewSteps = 2 * steps;
  double selfError = relativeRmse(image, renderer.renderScene(volume, scene, ignored));
  return {std::move(image), selfError};
}

}  // namespace haze::bench
