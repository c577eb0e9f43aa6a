// Test fixtures: one EGL context and renderer per test binary, procedural VDB files, image metrics.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include <glm/glm.hpp>
#include <gtest/gtest.h>

#include "egl_context.h"
#include "image_metrics.h"
#include "renderer.h"

namespace haze::test {

const Renderer& renderer();
const EglContext& context();
// A renderer of the test binary's context that lays volumes out as `layout` says (Dense or Sparse).
const Renderer& withLayout(VolumeLayout layout);

std::filesystem::path dataDir();     // tests/data in the source tree
std::filesystem::path outputDir();   // test-output/ in the build tree, for images written on failure
std::filesystem::path tempDir();     // a fresh folder per test binary

struct GridSpec {
  std::string name = "density";
  glm::ivec3 min{0}, max{0};          // inclusive index box of active voxels
  std::function<float(glm::ivec3)> value = [](glm::ivec3) { return 1.0f; };
  glm::dmat4 worldFromIndex{1.0};
  bool asTiles = false;                // fill with active tiles (8^3 aligned) instead of voxels
  bool levelSet = false;
  bool half = false;                   // write a HalfGrid (16-bit values, OpenVDB 11's type)
};
// Writes the grids to a .vdb file and returns its path.
std::filesystem::path writeVdb(const std::string& fileName, const std::vector<GridSpec>& grids);

// Loads, uploads and renders a scene whose volume is `file`.
Image renderFile(const std::filesystem::path& file, Scene scene, PassTimes* times = nullptr);

// The suites' small scene: `draft` quality at width x height, everything else the defaults.
Scene draftScene(int width, int height);

// Writes NAME.png (and NAME-expected.png, NAME-diff.png) under outputDir() for a person to look at.
void saveImages(const std::string& name, const Image& actual, const Image* expected = nullptr);

// True when the environment variable is set to 1.
bool envFlag(const char* name);

// The camera, lights and medium keys of bench/scenes/dense_cloud_toward_the_sun.json (the thin
// cloud at density scale 84, seen nearly into its sun): the slices map's weakest scene.
std::string denseCloudTowardTheSun();

}  // namespace haze::test
