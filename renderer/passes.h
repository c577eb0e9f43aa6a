// What the renderer's passes share (internal to renderer/): texture units, uniform setters,
// the light and solid blocks, and each light's parameters in the volume's local frame. The
// passes: volume_upload.cpp, light_map.cpp (attenuation and shadow maps), camera_pass.cpp.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <glm/gtc/type_ptr.hpp>

#include "error.h"
#include "gl.h"
#include "renderer.h"

namespace haze::pass {

constexpr int kMaxLights = Limits::kMaxLights;
static_assert(kMaxLights == 8, "camera.comp keeps the march state of 8 lights in two RGBA images");
constexpr int kBlock = 8;  // empty-space block edge, in voxels
// Texture units: density, block table, light maps, shadow maps, emission, blackbody colours,
// slices maps' warp knots.
constexpr int kLightMapUnit = 2, kShadowMapUnit = 3;  // every light's maps, one array each
constexpr int kEmissionUnit = 4;
constexpr int kLightKnotsUnit = 6;
constexpr int kTextureUnits = kLightKnotsUnit + 1;

struct SolidGpu {
  glm::vec4 a, b, albedo;
};

}  // namespace haze::pass

namespace haze {

struct VolumeTextures {
  Texture density;   // dense: the box's voxels; sparse: the brick atlas
  Texture emission;  // the same layout; empty without an emission grid
  Buffer blockTableData;
  Texture blockTable;  // texture buffer, RG32UI per block: max density bits, packed atlas position
};

struct MapTextures {
  // 2D array, per face: levels, coefficients/4 layers of RGBA16 (shaders/levels.glsl); dct,
  // RGBA32F (Kstart, Kcut, tau, sigma at Kcut), warp knots, coefficients/4 layers. Slices: a 3D
  // texture, R16, `coefficients` slices a face (shaders/slices.glsl).
  Texture attenuation;
  Texture knots;   // slices only: 2D array, RGBA32F, the warp knots, (W + 1) / 4 layers a face
  Texture shadow;  // 2D array, R32F, one layer per face; empty without solids
};

// Several lights' maps with their layers stacked, one light after another, as the camera pass
// binds them (camera_pass.cpp), and the maps they were copied from.
struct MapStack {
  std::vector<std::weak_ptr<const MapTextures>> sources;
  bool shadows = false;
  MapTextures stacked;
};

struct Renderer::Programs {
  std::string defines;
  Texture blackbody;  // 1D, RGBA32F: blackbodyColor over [kBlackbodyMinKelvin, kBlackbodyMaxKelvin]
  Program shadow;
  std::map<std::string, Program> compiled;  // by file and defines (Renderer::program)
  MapStack mapStack;  // the last render's of several lights, kept for the next one under them
};

}  // namespace haze

namespace haze::pass {

inline GLint location(GLuint program, const char* name) { return glGetUniformLocation(program, name); }
inline void set(GLuint p, const char* n, int v) { glProgramUniform1i(p, location(p, n), v); }
inline void set(GLuint p, const char* n, float v) { glProgramUniform1f(p, location(p, n), v); }
inline void set(GLuint p, const char* n, glm::vec3 v) { glProgramUniform3fv(p, location(p, n), 1, glm::value_ptr(v)); }
inline void set(GLuint p, const char* n, glm::ivec2 v) { glProgramUniform2iv(p, location(p, n), 1, glm::value_ptr(v)); }
inline void set(GLuint p, const char* n, glm::ivec3 v) { glProgramUniform3iv(p, location(p, n), 1, glm::value_ptr(v)); }
inline void set(GLuint p, const char* n, const glm::mat4& v) {
  glProgramUniformMatrix4fv(p, location(p, n), 1, GL_FALSE, glm::value_ptr(v));
}

// The volume uniforms every pass shares (common.glsl).
void setVolumeUniforms(GLuint program, const GpuVolume& volume, const Scene& scene);

Buffer solidsBuffer(const Scene& scene, const GpuVolume& volume);

// The light's own parameters in the local frame; the map projection is filled by fitProjection.
LightGpu lightBasics(const Light& light, const GpuVolume& volume);

// Layers a map of `kind` stacks per face: the DCT's range, warp and coefficients/4 (RGBA32F),
// levels' coefficients/4 (RGBA16), or the slices' 3D depth (one R16 slice a value).
int mapLayersPerFace(MapKind kind, int coefficients);

// The error for maps whose stacked layers (`total`) exceed what the GPU offers (`most`).
Error tooManyMapLayers(long total, long most);

// Lights and solids are uniform blocks, not storage buffers: every invocation reads the same
// light, and llvmpipe reads uniform blocks as scalars instead of per-lane gathers.
void bindLights(const std::vector<LightGpu>& lights, Buffer& buffer);

inline GLuint groups(int n, int size) { return GLuint((n + size - 1) / size); }

// An R32F 3D texture of `texels` for trilinear sampling, clamped at the edges; uploadBox fills
// the box of `size` texels at `at` from `voxels` (x fastest).
Texture voxelTexture(glm::ivec3 texels);
void uploadBox(const Texture& texture, glm::ivec3 at, glm::ivec3 size, const float* voxels);

}  // namespace haze::pass
