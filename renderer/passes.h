// What the renderer's passes share (internal to renderer/): texture units, uniform setters,
// the light and solid blocks, and each light's parameters in the volume's local frame. The
// passes: volume_upload.cpp, light_map.cpp (attenuation and shadow maps), camera_pass.cpp.
#pragma once

#include <string>
#include <vector>

#include <glm/gtc/type_ptr.hpp>

#include "renderer.h"

namespace haze::pass {

constexpr int kMaxLights = Limits::kMaxLights;
static_assert(kMaxLights == 8, "camera.comp keeps the march state of 8 lights in two RGBA images");
constexpr int kBlock = 8;  // empty-space block edge, in voxels
constexpr int kWarpSegments = 7;  // slices map: shaders/slices.glsl
constexpr int kKnotLayers = (kWarpSegments + 1) / 4;
static_assert((kWarpSegments + 1) % 4 == 0, "the knots K_0 .. K_W fill whole RGBA layers");
// Texture units: density, block maxima, light maps, shadow maps, emission, blackbody colours,
// slice ranges.
constexpr int kLightMapUnit = 2, kShadowMapUnit = 3;  // every light's maps, one array each
constexpr int kEmissionUnit = 4;
constexpr int kLightRangeUnit = 6;
constexpr int kTextureUnits = kLightRangeUnit + 1;

struct SolidGpu {
  glm::vec4 a, b, albedo;
};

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

// Lights and solids are uniform blocks, not storage buffers: every invocation reads the same
// light, and llvmpipe reads uniform blocks as scalars instead of per-lane gathers.
void bindLights(const std::vector<LightGpu>& lights, Buffer& buffer);

inline GLuint groups(int n, int size) { return GLuint((n + size - 1) / size); }

}  // namespace haze::pass
