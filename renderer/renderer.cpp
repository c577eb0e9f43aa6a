// Upload, light-map and camera passes; see renderer.h. Shader side: shaders/*.comp.
#include "renderer.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <tuple>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "blackbody.h"
#include "error.h"

namespace haze {
namespace {

constexpr int kMaxLights = Limits::kMaxLights;  // sampler arrays in camera.comp
static_assert(kMaxLights == 8, "camera.comp keeps the march state of 8 lights in two RGBA images");
constexpr int kBlock = 8;                       // empty-space block edge, in voxels
// Texture units: density, block maxima, light maps, shadow maps, emission, blackbody colours.
constexpr int kLightMapUnit = 2, kShadowMapUnit = 3;  // every light's maps, one array each
constexpr int kEmissionUnit = 4;
constexpr int kTextureUnits = kEmissionUnit + 2;

struct SolidGpu {
  glm::vec4 a, b, albedo;
};

GLint location(GLuint program, const char* name) { return glGetUniformLocation(program, name); }
void set(GLuint p, const char* n, int v) { glProgramUniform1i(p, location(p, n), v); }
void set(GLuint p, const char* n, float v) { glProgramUniform1f(p, location(p, n), v); }
void set(GLuint p, const char* n, glm::vec3 v) { glProgramUniform3fv(p, location(p, n), 1, glm::value_ptr(v)); }
void set(GLuint p, const char* n, glm::ivec2 v) { glProgramUniform2iv(p, location(p, n), 1, glm::value_ptr(v)); }
void set(GLuint p, const char* n, glm::ivec3 v) { glProgramUniform3iv(p, location(p, n), 1, glm::value_ptr(v)); }
void set(GLuint p, const char* n, const glm::mat4& v) {
  glProgramUniformMatrix4fv(p, location(p, n), 1, GL_FALSE, glm::value_ptr(v));
}

// The volume uniforms every pass shares (common.glsl).
void setVolumeUniforms(GLuint program, const GpuVolume& volume, const Scene& scene) {
  set(program, "voxelFromLocal", glm::mat4(volume.voxelFromLocal));
  set(program, "volumeDims", glm::vec3(volume.dims));
  set(program, "densityScale", float(scene.densityScale));
  set(program, "volumeEmpty", volume.empty ? 1 : 0);
  set(program, "sceneEpsilon", float(1e-5 * volume.diagonalWorld));
  glBindTextureUnit(0, volume.density.name());
  glBindTextureUnit(1, volume.blockMax.name());
}

// The layers of same-sized, same-format 2D arrays, one after another in a new array (an
// empty texture for one or none: the caller binds that one itself).
Texture stackLayers(const std::vector<const Texture*>& parts) {
  if (parts.size() < 2) return Texture{};
  GLint width = 0, height = 0, format = 0, total = 0;
  for (const Texture* part : parts) {
    GLint depth = 0;
    glGetTextureLevelParameteriv(part->name(), 0, GL_TEXTURE_WIDTH, &width);
    glGetTextureLevelParameteriv(part->name(), 0, GL_TEXTURE_HEIGHT, &height);
    glGetTextureLevelParameteriv(part->name(), 0, GL_TEXTURE_INTERNAL_FORMAT, &format);
    glGetTextureLevelParameteriv(part->name(), 0, GL_TEXTURE_DEPTH, &depth);
    total += depth;
  }
  GLint maxLayers = 0;
  glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &maxLayers);
  if (total > maxLayers)
    throw Error(ErrorCode::GpuUnavailable, "lights", "the lights' maps need " + std::to_string(total) +
                                                         " texture layers; this GL offers " + std::to_string(maxLayers));
  Texture stacked = createTexture(GL_TEXTURE_2D_ARRAY);
  glTextureStorage3D(stacked.name(), 1, GLenum(format), width, height, total);
  for (GLenum parameter : {GL_TEXTURE_MIN_FILTER, GL_TEXTURE_MAG_FILTER, GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T}) {
    GLint value = 0;
    glGetTextureParameteriv(parts[0]->name(), parameter, &value);
    glTextureParameteri(stacked.name(), parameter, value);
  }
  GLint layer = 0;
  for (const Texture* part : parts) {
    GLint depth = 0;
    glGetTextureLevelParameteriv(part->name(), 0, GL_TEXTURE_DEPTH, &depth);
    glCopyImageSubData(part->name(), GL_TEXTURE_2D_ARRAY, 0, 0, 0, 0, stacked.name(), GL_TEXTURE_2D_ARRAY, 0, 0, 0,
                       layer, width, height, depth);
    layer += depth;
  }
  return stacked;
}

Buffer solidsBuffer(const Scene& scene, const GpuVolume& volume) {
  std::vector<SolidGpu> solids;
  for (const Solid& s : scene.solids) {
    glm::dvec3 a = s.a - volume.originWorld;
    glm::dvec3 b = s.type == SolidType::Box ? s.b - volume.originWorld : s.b;
    solids.push_back({glm::vec4(glm::vec3(a), float(int(s.type))), glm::vec4(glm::vec3(b), float(s.radius)),
                      glm::vec4(glm::vec3(s.albedo), 0)});
  }
  solids.resize(Limits::kMaxSolids);  // the uniform block's fixed size
  Buffer buffer = createBuffer(GLsizeiptr(solids.size() * sizeof(SolidGpu)), solids.data());
  glBindBufferBase(GL_UNIFORM_BUFFER, 1, buffer.name());
  return buffer;
}

// The light's own parameters in the local frame; the map projection is filled by fitProjection.
LightGpu lightBasics(const Light& light, const GpuVolume& volume) {
  LightGpu g{};
  g.radiance = glm::vec4(glm::vec3(light.color * light.intensity), float(int(light.type)));
  g.position = glm::vec4(glm::vec3(light.position - volume.originWorld), 0.0f);
  g.direction = glm::vec4(glm::vec3(light.direction), float(std::cos(glm::radians(light.innerDeg))));
  g.params = glm::vec4(float(std::cos(glm::radians(light.outerDeg))), 1, 0, 1);
  return g;
}

// Rows: an orthonormal frame whose third axis is `axis`.
glm::dmat3 frameAlong(glm::dvec3 axis) {
  glm::dvec3 helper = std::abs(axis.y) < 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0);
  glm::dvec3 x = glm::normalize(glm::cross(helper, axis));
  glm::dvec3 y = glm::cross(axis, x);
  return glm::transpose(glm::dmat3(x, y, axis));  // lightFromLocal rotation
}

// Fits the light's map to the medium box and the finite solids.
void fitProjection(LightGpu& g, const Light& light, const GpuVolume& volume, const Scene& scene) {
  std::vector<glm::dvec3> points = volume.cornersLocal;
  if (light.type == LightType::Directional) {
    for (const Solid& s : scene.solids) {
      if (s.type == SolidType::Plane) continue;
      glm::dvec3 lo = s.type == SolidType::Box ? s.a : s.a - s.radius;
      glm::dvec3 hi = s.type == SolidType::Box ? s.b : s.a + s.radius;
      for (int i = 0; i < 8; ++i)
        points.push_back(glm::dvec3(i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z) -
                         volume.originWorld);
    }
  }
  if (points.empty()) points.push_back(glm::dvec3(0));

  glm::dvec3 lightPos = light.position - volume.originWorld;
  if (light.type == LightType::Directional) {
    glm::dmat3 rotation = frameAlong(light.direction);
    glm::dvec3 lo(INFINITY), hi(-INFINITY);
    for (const auto& p : points) {
      glm::dvec3 q = rotation * p;
      lo = glm::min(lo, q);
      hi = glm::max(hi, q);
    }
    glm::dvec2 span = glm::max(glm::dvec2(hi - lo), glm::dvec2(1e-6 * volume.diagonalWorld));
    glm::dvec2 margin = span * (2.0 / scene.quality.mapSize);  // keeps the box a texel inside the edge
    g.lightFromLocal = glm::mat4(glm::dmat4(rotation));
    g.ortho = glm::vec4(glm::vec2(glm::dvec2(lo) - margin), glm::vec2(span + 2.0 * margin));
    g.map.x = float(lo.z - 1e-3 * (hi.z - lo.z) - 1e-6 * volume.diagonalWorld);
    g.map.w = float((hi.z - g.map.x) * (1 + 1e-3) + 1e-6 * volume.diagonalWorld);
    g.params.z = 0;
  } else {
    // One frustum aimed at the box when it fits comfortably, else a cube around the light.
    glm::dvec3 axis = -lightPos;
    bool cube = glm::length(axis) < 1e-9 * volume.diagonalWorld;
    double tanHalf = 0;
    glm::dmat3 rotation(1.0);
    if (!cube) {
      rotation = frameAlong(glm::normalize(axis));
      for (const auto& p : volume.cornersLocal) {
        glm::dvec3 q = rotation * (p - lightPos);
        if (q.z <= 0.2 * glm::length(q)) { cube = true; break; }
        tanHalf = std::max({tanHalf, std::abs(q.x / q.z), std::abs(q.y / q.z)});
      }
      cube = cube || tanHalf > 2.5;
    }
    if (cube) {
      rotation = glm::dmat3(1.0);
      tanHalf = 1.0;
    } else {
      tanHalf = tanHalf * (1.0 + 4.0 / scene.quality.mapSize) + 1e-9;
    }
    g.lightFromLocal = glm::mat4(glm::dmat4(rotation) * glm::translate(glm::dmat4(1.0), -lightPos));
    double farthest = 0;
    for (const auto& p : volume.cornersLocal) farthest = std::max(farthest, glm::length(p - lightPos));
    g.map.w = float(farthest * (1 + 1e-3) + 1e-6 * volume.diagonalWorld);
    g.params.y = cube ? 6.0f : 1.0f;
    g.params.z = 1;
    g.params.w = float(tanHalf);
  }
  g.localFromLight = glm::inverse(g.lightFromLocal);
  g.map.y = float(scene.quality.mapSize);
}

// Lights and solids are uniform blocks, not storage buffers: every invocation reads the same
// light, and llvmpipe reads uniform blocks as scalars instead of per-lane gathers.
void bindLights(const std::vector<LightGpu>& lights, Buffer& buffer) {
  std::vector<LightGpu> data = lights;
  data.resize(kMaxLights);  // the uniform block's fixed size
  buffer = createBuffer(GLsizeiptr(data.size() * sizeof(LightGpu)), data.data());
  glBindBufferBase(GL_UNIFORM_BUFFER, 0, buffer.name());
}

GLuint groups(int n, int size) { return GLuint((n + size - 1) / size); }

// A float literal for GLSL that keeps the value's digits (std::to_string prints 6 decimals).
std::string glslFloat(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9e", value);
  return text;
}

// A dense R32F voxel block for trilinear sampling: voxel n at texel n, clamped at the edges.
Texture voxelTexture(glm::ivec3 dims, const float* voxels) {
  Texture texture = createTexture(GL_TEXTURE_3D);
  glTextureStorage3D(texture.name(), 1, GL_R32F, dims.x, dims.y, dims.z);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTextureSubImage3D(texture.name(), 0, 0, 0, 0, dims.x, dims.y, dims.z, GL_RED, GL_FLOAT, voxels);
  for (GLenum wrap : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
    glTextureParameteri(texture.name(), wrap, GL_CLAMP_TO_EDGE);
  glTextureParameteri(texture.name(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTextureParameteri(texture.name(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  return texture;
}

}  // namespace

std::vector<unsigned char> encodeImage(const Image& image, const Output& output) {
  return output.format == "png" ? encodePng(image, output.exposure, output.transparent) : encodeExr(image, output.half);
}

double PassTimes::total() const {
  double sum = 0;
  for (const auto& [name, ms] : ms) sum += ms;
  return sum;
}

std::string lightMapKey(const std::string& volumeKey, const Scene& scene, int index) {
  const Light& l = scene.lights.at(index);
  std::string key = volumeKey + "|grid=" + scene.grid;
  char buffer[512];
  auto v3 = [](const glm::dvec3& v) {
    char b[96];
    std::snprintf(b, sizeof b, "%.17g,%.17g,%.17g", v.x, v.y, v.z);
    return std::string(b);
  };
  // Spot angles, colour and intensity are applied in the camera pass: not part of the map.
  std::snprintf(buffer, sizeof buffer, "|light=%d|sigma=%.17g|map=%s,%d,%d,%d", int(l.type), scene.densityScale,
                mapKindName(scene.quality.map), scene.quality.mapSize, scene.quality.coefficients,
                scene.quality.lightSteps);
  key += buffer;
  key += l.type == LightType::Directional ? "|dir=" + v3(l.direction) : "|pos=" + v3(l.position);
  for (const Solid& s : scene.solids) {
    std::snprintf(buffer, sizeof buffer, "|solid=%d,%.17g", int(s.type), s.radius);
    key += buffer + v3(s.a) + ";" + v3(s.b);
  }
  return key;
}

MapReport analyseLightMap(const LightMap& map) {
  const int size = int(map.projection.map.y), faces = int(map.projection.params.y);
  const bool levels = map.kind == MapKind::Levels;
  const int perFace = (levels ? 0 : 2) + map.coefficientCount / 4;
  const std::size_t layerFloats = std::size_t(size) * size * 4;
  std::vector<float> data(layerFloats * faces * perFace);
  glGetTextureImage(map.attenuation.name(), 0, GL_RGBA, GL_FLOAT, GLsizei(data.size() * sizeof(float)), data.data());
  checkGl("light map read-back");

  constexpr int kPoints = 65;
  constexpr double kSlack = 1e-3;  // range violations count from 1e-3 in transmittance
  const bool transmittanceBasis = map.basis == MapBasis::Transmittance;
  MapReport report;
  double riseSum = 0;
  std::vector<double> c(map.coefficientCount);
  for (int face = 0; face < faces; ++face)
    for (std::size_t texel = 0; texel < std::size_t(size) * size; ++texel) {
      for (int k = 0; k < map.coefficientCount; ++k)
        c[k] = data[std::size_t(face * perFace + (levels ? 0 : 2) + k / 4) * layerFloats + texel * 4 + k % 4];
      const float* range = &data[std::size_t(face * perFace) * layerFloats + texel * 4];
      // Levels: c = Kstart, Kend, G, knot depths (shaders/levels.glsl); DCT: the series.
      if (levels ? !(c[2] > 0 && c[1] > c[0]) : !(range[1] > range[0])) continue;
      // Levels: tau at level g is g / (1 - g) (shaders/levels.glsl).
      auto tauOfLevel = [](double g) { return g / (1 - g); };
      const double tauCut = range[2], lowestT = std::exp(-(levels ? tauOfLevel(c[2]) : tauCut));
      const int knots = map.coefficientCount - 2;
      double lowest = 1, rise = 0;
      for (int p = 0; p < kPoints; ++p) {
        double raw;
        if (levels) {
          // The knot interval holding x, then tau linear in it (the shader's cubic through the same
          // knots is monotone as well: it can only lie between them).
          double x = c[0] + (c[1] - c[0]) * p / (kPoints - 1), lo = c[0], hi = c[1];
          int n = 0;
          for (int j = 1; j < knots; ++j) {
            if (c[j + 2] <= x) { lo = c[j + 2]; n = j; }
            else hi = std::min(hi, c[j + 2]);
          }
          double f = hi > lo ? std::clamp((x - lo) / (hi - lo), 0.0, 1.0) : 1.0;
          double tauLo = tauOfLevel(double(n) / knots * c[2]), tauHi = tauOfLevel(double(n + 1) / knots * c[2]);
          raw = std::exp(-(tauLo + f * (tauHi - tauLo)));
        } else {
          // The series at x by the Chebyshev recurrence, as shaders/common.glsl evaluates it.
          double c1 = std::cos(M_PI * double(p) / (kPoints - 1)), cPrev = c1, cCur = 1, v = -0.5 * c[0];
          for (int k = 0; k < map.coefficientCount; ++k) {
            v += c[k] * cCur;
            double cNext = 2 * c1 * cCur - cPrev;
            cPrev = cCur;
            cCur = cNext;
          }
          raw = transmittanceBasis ? v : std::exp(-v);
        }
        if (raw > 1 + kSlack || raw < lowestT - kSlack) ++report.rangeViolations;
        double t = std::clamp(raw, lowestT, 1.0);
        rise = std::max(rise, t - lowest);
        lowest = std::min(lowest, t);
      }
      ++report.rays;
      report.samples += kPoints;
      report.maxRise = std::max(report.maxRise, rise);
      riseSum += rise;
    }
  report.meanRise = report.rays > 0 ? riseSum / double(report.rays) : 0.0;
  return report;
}

Renderer::Renderer() {
  GLint units = 0;
  glGetIntegerv(GL_MAX_COMPUTE_TEXTURE_IMAGE_UNITS, &units);
  if (units < kTextureUnits)
    throw Error(ErrorCode::GpuUnavailable, "", "the GL implementation offers " + std::to_string(units) +
                                                   " compute texture units; Haze needs " + std::to_string(kTextureUnits));
  defines_ = "#define BLOCK " + std::to_string(kBlock) + "\n#define MAX_LIGHTS " + std::to_string(kMaxLights) +
             "\n#define MAX_SOLIDS " + std::to_string(Limits::kMaxSolids) +
             "\n#define LIGHT_MAP_BINDING " + std::to_string(kLightMapUnit) +
             "\n#define SHADOW_MAP_BINDING " + std::to_string(kShadowMapUnit) +
             "\n#define EMISSION_BINDING " + std::to_string(kEmissionUnit) +
             "\n#define BLACKBODY_BINDING " + std::to_string(kEmissionUnit + 1) +
             "\n#define BLACKBODY_MIN " + std::to_string(kBlackbodyMinKelvin) +
             "\n#define BLACKBODY_MAX " + std::to_string(kBlackbodyMaxKelvin) +
             "\n#define BLACKBODY_SCALE " + glslFloat(kBlackbodyScale) + "\n";
  std::vector<glm::vec4> colours(256);
  for (std::size_t i = 0; i < colours.size(); ++i)
    colours[i] = glm::vec4(glm::vec3(blackbodyColor(kBlackbodyMinKelvin + (kBlackbodyMaxKelvin - kBlackbodyMinKelvin) *
                                                                            double(i) / double(colours.size() - 1))),
                           1.0f);
  blackbody_ = createTexture(GL_TEXTURE_1D);
  glTextureStorage1D(blackbody_.name(), 1, GL_RGBA32F, GLsizei(colours.size()));
  glTextureSubImage1D(blackbody_.name(), 0, 0, GLsizei(colours.size()), GL_RGBA, GL_FLOAT, colours.data());
  glTextureParameteri(blackbody_.name(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTextureParameteri(blackbody_.name(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(blackbody_.name(), GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  shadowProgram_ = buildComputeProgram("shadow_map.comp", defines_);
  dualProgram_ = buildComputeProgram("camera.comp", defines_ + "#define METHOD_DUAL 1\n");
}

namespace {
// The defines that size a map's programs: CHANNELS for levels, COEFFICIENTS for the DCT.
std::string mapDefines(MapKind kind, int coefficients) {
  return std::string(kind == MapKind::Levels ? "#define CHANNELS " : "#define COEFFICIENTS ") +
         std::to_string(coefficients) + "\n";
}
}  // namespace

const Program& Renderer::lightProgram(MapKind kind, int coefficients) const {
  auto [it, added] = lightPrograms_.try_emplace(ProgramKey{kind, coefficients});
  if (added)
    it->second = buildComputeProgram(kind == MapKind::Levels ? "light_levels.comp" : "light_map.comp",
                                     defines_ + mapDefines(kind, coefficients));
  return it->second;
}

const Program& Renderer::afmProgram(MapKind kind, int coefficients) const {
  auto [it, added] = afmPrograms_.try_emplace(ProgramKey{kind, coefficients});
  if (added)
    it->second = buildComputeProgram("camera.comp", defines_ + "#define METHOD_AFM 1\n" + mapDefines(kind, coefficients));
  return it->second;
}

GpuVolume Renderer::upload(const Volume& volume) const {
  GpuVolume gpu;
  std::vector<float> blockMax(1, 0.0f);
  std::vector<float> density(1, 0.0f);
  if (!volume.empty()) {
    GLint max3d = 0;
    glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max3d);
    if (glm::any(glm::greaterThan(volume.dims, glm::ivec3(max3d))))
      throw Error(ErrorCode::VolumeTooLarge, volume.file,
                  "the dense block is " + std::to_string(volume.dims.x) + "x" + std::to_string(volume.dims.y) + "x" +
                      std::to_string(volume.dims.z) + " voxels; this GPU's 3D textures are at most " +
                      std::to_string(max3d) + " per side");
    gpu.empty = false;
    gpu.dims = volume.dims;
    glm::dmat4 indexFromVoxel = glm::translate(glm::dmat4(1.0), glm::dvec3(volume.indexMin));
    glm::dmat4 worldFromVoxel = volume.worldFromIndex * indexFromVoxel;
    glm::dvec3 centreVoxel = 0.5 * glm::dvec3(volume.dims - 1);
    gpu.originWorld = glm::dvec3(worldFromVoxel * glm::dvec4(centreVoxel, 1.0));
    gpu.voxelFromLocal = glm::inverse(worldFromVoxel) * glm::translate(glm::dmat4(1.0), gpu.originWorld);
    for (const auto& c : volume.worldCorners()) gpu.cornersLocal.push_back(c - gpu.originWorld);
    std::tie(gpu.worldMin, gpu.worldMax) = volume.worldBounds();
    gpu.diagonalWorld = glm::length(gpu.cornersLocal[7] - gpu.cornersLocal[0]);
    // Block b covers voxel coordinates [b*B, (b+1)*B]: every voxel a trilinear sample there reads.
    gpu.blocks = glm::max(glm::ivec3(1), (volume.dims - 1 + kBlock - 1) / kBlock);
    blockMax.assign(std::size_t(gpu.blocks.x) * gpu.blocks.y * gpu.blocks.z, 0.0f);
    for (int z = 0; z < volume.dims.z; ++z)
      for (int y = 0; y < volume.dims.y; ++y)
        for (int x = 0; x < volume.dims.x; ++x) {
          const std::size_t at = (std::size_t(z) * volume.dims.y + y) * volume.dims.x + x;
          float d = volume.density[at];
          // An emitting voxel keeps its block from being skipped, however thin the medium.
          if (!volume.emission.empty() && volume.emission[at] > 0) d = std::max(d, 1e-30f);
          if (d == 0) continue;
          glm::ivec3 v(x, y, z);
          glm::ivec3 hi = glm::min(v / kBlock, gpu.blocks - 1);
          glm::ivec3 lo = glm::max((v - 1) / kBlock, glm::ivec3(0));
          lo = glm::min(lo, hi);
          for (int bz = lo.z; bz <= hi.z; ++bz)
            for (int by = lo.y; by <= hi.y; ++by)
              for (int bx = lo.x; bx <= hi.x; ++bx) {
                float& m = blockMax[(std::size_t(bz) * gpu.blocks.y + by) * gpu.blocks.x + bx];
                m = std::max(m, d);
              }
        }
  }
  gpu.density = voxelTexture(gpu.dims, gpu.empty ? density.data() : volume.density.data());
  gpu.blockMax = createTexture(GL_TEXTURE_3D);
  glTextureStorage3D(gpu.blockMax.name(), 1, GL_R32F, gpu.blocks.x, gpu.blocks.y, gpu.blocks.z);
  glTextureSubImage3D(gpu.blockMax.name(), 0, 0, 0, 0, gpu.blocks.x, gpu.blocks.y, gpu.blocks.z, GL_RED, GL_FLOAT,
                      blockMax.data());
  glTextureParameteri(gpu.blockMax.name(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(gpu.blockMax.name(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  gpu.bytes = (std::uint64_t(gpu.dims.x) * gpu.dims.y * gpu.dims.z + blockMax.size()) * sizeof(float);
  if (!gpu.empty && !volume.emission.empty()) {
    gpu.emission = voxelTexture(gpu.dims, volume.emission.data());
    gpu.bytes += std::uint64_t(gpu.dims.x) * gpu.dims.y * gpu.dims.z * sizeof(float);
  }
  checkGl("volume upload");
  return gpu;
}

// Levels (shaders/light_levels.comp): the march, then the fill of empty texels' knots.
void Renderer::buildLevels(const GpuVolume& volume, const Scene& scene, LightMap& map) const {
  const int size = scene.quality.mapSize, faces = int(map.projection.params.y);
  const int layers = faces * scene.quality.coefficients / 4;
  map.attenuation = createTexture(GL_TEXTURE_2D_ARRAY);
  glTextureStorage3D(map.attenuation.name(), 1, GL_RGBA16, size, size, layers);
  glTextureParameteri(map.attenuation.name(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTextureParameteri(map.attenuation.name(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(map.attenuation.name(), GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(map.attenuation.name(), GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  GLuint program = lightProgram(MapKind::Levels, scene.quality.coefficients).name();
  glUseProgram(program);
  setVolumeUniforms(program, volume, scene);
  set(program, "lightIndex", 0);
  set(program, "lightSteps", scene.quality.lightSteps);
  glBindImageTexture(0, map.attenuation.name(), 0, GL_TRUE, 0, GL_READ_WRITE, GL_RGBA16);
  for (int fill = 0; fill < 2; ++fill) {
    set(program, "fillPass", fill);
    glDispatchCompute(groups(size, 8), groups(size, 8), GLuint(faces));
    glMemoryBarrier(fill == 0 ? GL_SHADER_IMAGE_ACCESS_BARRIER_BIT : GL_TEXTURE_FETCH_BARRIER_BIT);
  }
  map.bytes = std::uint64_t(size) * size * layers * 8;
}

// The seed's DCT (shaders/light_map.comp) with tuning.map's variant.
void Renderer::buildDct(const GpuVolume& volume, const Scene& scene, LightMap& map) const {
  const int size = scene.quality.mapSize, faces = int(map.projection.params.y);
  const int layers = faces * (2 + scene.quality.coefficients / 4);
  map.attenuation = createTexture(GL_TEXTURE_2D_ARRAY);
  glTextureStorage3D(map.attenuation.name(), 1, GL_RGBA32F, size, size, layers);
  GLuint program = lightProgram(MapKind::Dct, scene.quality.coefficients).name();
  glUseProgram(program);
  setVolumeUniforms(program, volume, scene);
  set(program, "lightIndex", 0);
  set(program, "lightSteps", scene.quality.lightSteps);
  set(program, "transmittanceBasis", map.basis == MapBasis::Transmittance ? 1 : 0);
  set(program, "cutAtTau", tuning.map.cut ? 1 : 0);
  set(program, "warp", tuning.map.warp ? 1 : 0);
  set(program, "windowMode", int(tuning.map.window));
  set(program, "monotoneTolerance", float(tuning.map.riseTolerance));
  glBindImageTexture(0, map.attenuation.name(), 0, GL_TRUE, 0, GL_WRITE_ONLY, GL_RGBA32F);
  glDispatchCompute(groups(size, 8), groups(size, 8), GLuint(faces));
  glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
  map.bytes = std::uint64_t(size) * size * layers * 16;
}

LightMap Renderer::buildLightMap(const GpuVolume& volume, const Scene& scene, int index, PassTimes& times) const {
  const Light& light = scene.lights.at(index);
  LightMap map;
  map.projection = lightBasics(light, volume);
  fitProjection(map.projection, light, volume, scene);
  map.projection.radiance = glm::vec4(0, 0, 0, map.projection.radiance.w);
  map.kind = scene.quality.map;
  map.coefficientCount = scene.quality.coefficients;
  map.basis = tuning.map.basis;
  map.projection.map.z = map.kind == MapKind::Dct && map.basis == MapBasis::Transmittance ? 1.0f : 0.0f;

  const int size = scene.quality.mapSize;
  const int faces = int(map.projection.params.y);
  Buffer lights;
  bindLights({map.projection}, lights);
  Buffer solids = solidsBuffer(scene, volume);

  Stopwatch lightClock;
  if (map.kind == MapKind::Levels) buildLevels(volume, scene, map);
  else buildDct(volume, scene, map);
  glFinish();
  times.add("light_map_" + std::to_string(index), lightClock.ms());

  if (!scene.solids.empty()) {
    Stopwatch shadowClock;
    map.shadow = createTexture(GL_TEXTURE_2D_ARRAY);
    glTextureStorage3D(map.shadow.name(), 1, GL_R32F, size, size, faces);
    glTextureParameteri(map.shadow.name(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(map.shadow.name(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    GLuint program = shadowProgram_.name();
    glUseProgram(program);
    setVolumeUniforms(program, volume, scene);
    set(program, "lightIndex", 0);
    set(program, "solidCount", int(scene.solids.size()));
    glBindImageTexture(0, map.shadow.name(), 0, GL_TRUE, 0, GL_WRITE_ONLY, GL_R32F);
    glDispatchCompute(groups(size, 8), groups(size, 8), GLuint(faces));
    glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
    glFinish();
    times.add("shadow_map_" + std::to_string(index), shadowClock.ms());
    map.bytes += std::uint64_t(size) * size * faces * 4;
  }
  checkGl("light map pass");
  return map;
}

Image Renderer::render(const GpuVolume& volume, const Scene& scene, const std::vector<const LightMap*>& maps,
                       PassTimes& times) const {
  const bool afm = scene.method == Method::Afm;
  if (afm && maps.size() != scene.lights.size())
    throw Error(ErrorCode::Internal, "", "render: one light map per light is required for afm");
  for (const LightMap* map : maps)
    if (afm && (map->coefficientCount != scene.quality.coefficients || map->kind != scene.quality.map))
      throw Error(ErrorCode::Internal, "", "render: a light map was built with other parameters than the scene's");
  Stopwatch cameraClock;
  Camera camera = scene.camera.value_or(Camera{});
  if (!scene.camera && !volume.empty) camera = frameCamera(volume.worldMin, volume.worldMax);

  std::vector<LightGpu> lightData;
  int firstFace = 0;
  for (std::size_t i = 0; i < scene.lights.size(); ++i) {
    LightGpu g = lightBasics(scene.lights[i], volume);
    if (afm) {
      LightGpu fitted = maps[i]->projection;
      fitted.radiance = g.radiance;
      fitted.params.x = g.params.x;    // spot cone: applied here, not baked into the map
      fitted.direction.w = g.direction.w;
      g = fitted;
      g.position.w = float(firstFace);  // where its faces start in the stacked layers
      firstFace += int(g.params.y);
    }
    lightData.push_back(g);
  }
  Buffer lights;
  bindLights(lightData, lights);
  Buffer solids = solidsBuffer(scene, volume);

  const int width = scene.output.width, height = scene.output.height;
  Texture target = createTexture(GL_TEXTURE_2D);
  glTextureStorage2D(target.name(), 1, GL_RGBA32F, width, height);
  GLuint program = afm ? afmProgram(scene.quality.map, scene.quality.coefficients).name() : dualProgram_.name();
  glUseProgram(program);
  setVolumeUniforms(program, volume, scene);
  // One array of every light's map layers (and one of shadow layers): a dynamically indexed
  // array of samplers costs llvmpipe a third of the camera pass, even in programs that never
  // read a map. With one light its own textures serve.
  Texture attenuationLayers, shadowLayers;
  if (afm && !maps.empty()) {
    std::vector<const Texture*> attenuation, shadow;
    for (const LightMap* map : maps) {
      attenuation.push_back(&map->attenuation);
      shadow.push_back(&map->shadow);
    }
    attenuationLayers = stackLayers(attenuation);
    glBindTextureUnit(kLightMapUnit, maps.size() == 1 ? maps[0]->attenuation.name() : attenuationLayers.name());
    if (!scene.solids.empty()) {
      shadowLayers = stackLayers(shadow);
      glBindTextureUnit(kShadowMapUnit, maps.size() == 1 ? maps[0]->shadow.name() : shadowLayers.name());
    }
  }
  glm::dvec3 right = glm::cross(camera.forward, camera.up);
  set(program, "cameraPosition", glm::vec3(camera.position - volume.originWorld));
  set(program, "cameraForward", glm::vec3(camera.forward));
  set(program, "cameraRight", glm::vec3(right));
  set(program, "cameraUp", glm::vec3(camera.up));
  set(program, "tanHalfFovY", float(std::tan(glm::radians(camera.fovYDeg) * 0.5)));
  set(program, "imageSize", glm::ivec2(width, height));
  set(program, "lightCount", int(scene.lights.size()));
  set(program, "solidCount", int(scene.solids.size()));
  set(program, "albedo", glm::vec3(scene.albedo));
  set(program, "anisotropy", float(scene.anisotropy));
  set(program, "background", glm::vec3(scene.background));
  set(program, "transparent", scene.output.transparent ? 1 : 0);
  set(program, "viewStepWorld", float(volume.diagonalWorld / scene.quality.viewSteps));
  set(program, "lightStepWorld", float(volume.diagonalWorld / scene.quality.lightSteps));
  set(program, "blockCount", volume.blocks);
  set(program, "skipEmpty", tuning.skipEmpty ? 1 : 0);
  set(program, "earlyStop", tuning.earlyStop ? 1 : 0);
  // Emission: only where the scene asks for it and the volume carries the grid.
  // The caller loads the volume with the scene's emission grid (loadVolume's emissionGrid).
  assert(!scene.emission || volume.empty || volume.emission.name() != 0);
  const bool emits = scene.emission && volume.emission.name() != 0;
  set(program, "emissionMode", !emits ? 0 : scene.emission->mode == EmissionMode::Color ? 1 : 2);
  set(program, "emissionScale", emits && scene.emission->mode == EmissionMode::Color
                                    ? glm::vec3(scene.emission->color * scene.emission->intensity)
                                    : glm::vec3(emits ? float(scene.emission->intensity) : 0.0f));
  set(program, "temperatureScale", emits ? float(scene.emission->temperatureScale) : 0.0f);
  glBindTextureUnit(kEmissionUnit, emits ? volume.emission.name() : volume.density.name());
  glBindTextureUnit(kEmissionUnit + 1, blackbody_.name());
  std::uint32_t zeroCounts[10] = {};  // camera.comp's Counts: five 64-bit counts as (low, high)
  Buffer counts = createBuffer(sizeof zeroCounts, zeroCounts);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, counts.name());
  glBindImageTexture(0, target.name(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA32F);
  std::vector<Texture> marchState;
  for (GLuint unit = 1; unit <= 4; ++unit) {
    marchState.push_back(createTexture(GL_TEXTURE_2D));
    glTextureStorage2D(marchState.back().name(), 1, GL_RGBA32F, width, height);
    glBindImageTexture(unit, marchState.back().name(), 0, GL_FALSE, 0, GL_READ_WRITE, GL_RGBA32F);
  }

  // Chunks of the march per dispatch, so no invocation runs more than kLoopBudget loop
  // iterations (llvmpipe stops a shader's loops after 65535 in all; see camera.comp).
  constexpr long kLoopBudget = 32768;
  const long lightLoops = long(scene.lights.size()), solidLoops = long(scene.solids.size());
  // Loops per light lookup, counted as if none unrolled: the levels search runs over every
  // layer and channel; the DCT's series, 6. Point lights add the 3-node quadrature.
  const long layers = scene.quality.coefficients / 4;
  const long lookupLoops = scene.quality.map == MapKind::Dct ? 6 : 2 + 5 * layers;
  const long perStep = afm ? 1 + lightLoops * (lookupLoops + 4 + solidLoops)
                           : 1 + 2 * lightLoops * ((scene.quality.lightSteps + 5) / 4 + solidLoops + 2);
  const int chunkIterations = int(std::max(1L, kLoopBudget / perStep));
  const int maxIterations = 2 * scene.quality.viewSteps + 16;  // each iteration advances >= half a step
  const int chunks = (maxIterations + chunkIterations - 1) / chunkIterations;
  set(program, "chunkIterations", chunkIterations);
  // Tiles keep each dispatch short (GPU watchdogs) and let llvmpipe spread them over cores.
  constexpr int kTile = 64;
  for (int chunk = 0; chunk < chunks; ++chunk) {
    set(program, "firstChunk", chunk == 0 ? 1 : 0);
    set(program, "lastChunk", chunk == chunks - 1 ? 1 : 0);
    for (int y = 0; y < height; y += kTile)
      for (int x = 0; x < width; x += kTile) {
        set(program, "tileOrigin", glm::ivec2(x, y));
        glDispatchCompute(groups(std::min(kTile, width - x), 8), groups(std::min(kTile, height - y), 8), 1);
      }
    glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
  }
  glMemoryBarrier(GL_TEXTURE_UPDATE_BARRIER_BIT | GL_BUFFER_UPDATE_BARRIER_BIT);
  glFinish();
  times.add("camera", cameraClock.ms());

  Stopwatch readClock;
  Image image;
  image.width = width;
  image.height = height;
  image.rgba.resize(std::size_t(width) * height * 4);
  glGetTextureImage(target.name(), 0, GL_RGBA, GL_FLOAT, GLsizei(image.rgba.size() * sizeof(float)), image.rgba.data());
  std::uint32_t c[10];
  glGetNamedBufferSubData(counts.name(), 0, sizeof c, c);
  auto count = [&c](int i) { return std::uint64_t(c[i]) | std::uint64_t(c[i + 1]) << 32; };
  times.march = {std::uint64_t(width) * height, count(0), count(2), count(4), count(6), count(8)};
  checkGl("camera pass");
  times.add("readback", readClock.ms());
  return image;
}

Image Renderer::renderScene(const GpuVolume& volume, const Scene& scene, PassTimes& times) const {
  std::vector<LightMap> maps;
  std::vector<const LightMap*> pointers;
  if (scene.method == Method::Afm) {
    for (std::size_t i = 0; i < scene.lights.size(); ++i) maps.push_back(buildLightMap(volume, scene, int(i), times));
    for (const auto& m : maps) pointers.push_back(&m);
  }
  return render(volume, scene, pointers, times);
}

}  // namespace haze
