// The AFM renderer: volume upload, per-light attenuation maps, the camera pass, and the
// dual-ray-marching reference. Needs a current EglContext; knows nothing of HTTP.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "gl.h"
#include "image.h"
#include "scene.h"
#include "volume.h"

namespace haze {

// Milliseconds per pass that ran, in order; passes a scene did not need are absent.
struct PassTimes {
  std::vector<std::pair<std::string, double>> ms;
  void add(const std::string& pass, double milliseconds) { ms.emplace_back(pass, milliseconds); }
  double total() const;
};

// Milliseconds since construction (steady clock).
class Stopwatch {
 public:
  double ms() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// The image file `output` asks for: PNG (sRGB, exposure, straight alpha when transparent) or EXR.
std::vector<unsigned char> encodeImage(const Image& image, const Output& output);

// std430 mirror of LightData in shaders/common.glsl.
struct LightGpu {
  glm::vec4 radiance;
  glm::vec4 position;
  glm::vec4 direction;
  glm::vec4 params;
  glm::mat4 lightFromLocal;
  glm::mat4 localFromLight;
  glm::vec4 ortho;
  glm::vec4 map;
};

// A volume resident on the GPU, in its local frame (world minus `originWorld`).
struct GpuVolume {
  Texture density;
  Texture blockMax;
  glm::ivec3 dims{1};
  glm::ivec3 blocks{1};
  bool empty = true;
  glm::dvec3 originWorld{0};
  glm::dmat4 voxelFromLocal{1};
  std::vector<glm::dvec3> cornersLocal;  // the medium box's 8 corners
  glm::dvec3 worldMin{0}, worldMax{0};    // the axis-aligned world box around them
  double diagonalWorld = 1;
  double minVoxelWorld = 1;  // shortest voxel edge in world units
  std::uint64_t bytes = 0;
};

// One light's attenuation map (and shadow map when the scene has solids). It depends on the
// volume, grid, light geometry, density scale, solids and map parameters only: lightMapKey.
struct LightMap {
  Texture coefficients;  // 2D array, RGBA32F: per face (Kstart, Kcut, tau, sigma at Kcut), then coefficients/4 layers
  Texture shadow;        // 2D array, R32F, one layer per face; empty without solids
  LightGpu projection;   // radiance left zero: it does not change the map
  int coefficientCount = 0;
  std::uint64_t bytes = 0;
};

// Everything that changes light `index`'s map, as a string, prefixed by `volumeKey`.
std::string lightMapKey(const std::string& volumeKey, const Scene& scene, int index);

class Renderer {
 public:
  Renderer();  // compiles the programs; a context must be current
  GpuVolume upload(const Volume& volume) const;
  LightMap buildLightMap(const GpuVolume& volume, const Scene& scene, int index, PassTimes& times) const;
  // `maps` holds one map per scene light for Method::Afm and is ignored for Method::Dual.
  Image render(const GpuVolume& volume, const Scene& scene, const std::vector<const LightMap*>& maps,
               PassTimes& times) const;
  // Builds whatever maps the method needs, then renders.
  Image renderScene(const GpuVolume& volume, const Scene& scene, PassTimes& times) const;

 private:
  // The light and afm camera programs are compiled per coefficient count (a compile-time
  // constant, so their loops unroll into registers), on first use.
  const Program& lightProgram(int coefficients) const;
  const Program& afmProgram(int coefficients) const;

  std::string defines_;
  Program shadowProgram_, dualProgram_;
  mutable std::map<int, Program> lightPrograms_, afmPrograms_;
};

}  // namespace haze
