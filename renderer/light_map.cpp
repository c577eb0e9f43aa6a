// Light maps: per light, the attenuation map (levels, shaders/light_march.comp, or the DCT,
// shaders/light_map.comp) and, with solids, the shadow map (shaders/shadow_map.comp); their
// cache key and their read-back analysis.
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>

#include <glm/gtc/matrix_transform.hpp>

#include "error.h"
#include "passes.h"

namespace haze {
namespace {

using namespace pass;

// Rows: an orthonormal frame whose third axis is `axis`.
glm::dmat3 frameAlong(glm::dvec3 axis) {
  glm::dvec3 helper = std::abs(axis.y) < 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0);
  glm::dvec3 x = glm::normalize(glm::cross(helper, axis));
  glm::dvec3 y = glm::cross(axis, x);
  return glm::transpose(glm::dmat3(x, y, axis));  // lightFromLocal rotation
}

// Linear filtering, clamped at the edges: the camera pass blends neighbouring texels (and slices).
void filterLinearClamped(const Texture& texture) {
  for (GLenum p : {GL_TEXTURE_MIN_FILTER, GL_TEXTURE_MAG_FILTER}) glTextureParameteri(texture.name(), p, GL_LINEAR);
  for (GLenum p : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
    glTextureParameteri(texture.name(), p, GL_CLAMP_TO_EDGE);
}

// shaders/light_march.comp's two dispatches: the march of every texel, then the fill of the
// texels whose ray misses the medium (it reads its neighbours' results).
void marchAndFill(GLuint program, int size, int faces) {
  for (int fill = 0; fill < 2; ++fill) {
    set(program, "fillPass", fill);
    glDispatchCompute(groups(size, 8), groups(size, 8), GLuint(faces));
    glMemoryBarrier(fill == 0 ? GL_SHADER_IMAGE_ACCESS_BARRIER_BIT : GL_TEXTURE_FETCH_BARRIER_BIT);
  }
}

// A point or spot light's perspective map: one frustum aimed at the box when all of it lies
// within 2.5 x tan of the axis, else a cube of six 90-degree faces around the light. A spot
// whose cone is narrower than that (tan of outer_deg within 2.5, and within the box's frustum
// where there is one) gets a frustum around its cone instead, since its light reaches nothing
// outside it: a spot inside the box builds one face, not six, and a narrow one only the
// texels its beam covers. The cone's map keeps the texels as fine (in angle) as those of the
// map it replaces, so it costs less at the same accuracy; a named map_size applies as it is.
struct Perspective {
  glm::dmat3 rotation{1.0};  // lightFromLocal's rotation: +z along the frustum's axis
  double tanHalf = 1.0;      // of the frustum's half-angle, margin included
  int size = 0;              // texels a side of each face
  bool cube = false;
  bool cone = false;         // the frustum is the spot's cone
  bool around = false;       // the light sits inside or around the box: its box map is a cube
};

Perspective fitPerspective(const Light& light, const GpuVolume& volume, const Quality& quality) {
  const glm::dvec3 lightPos = light.position - volume.originWorld;
  // A margin of two texels keeps the box (or the cone) inside the map's edge.
  auto withMargin = [](double tanHalf, int size) { return tanHalf * (1.0 + 4.0 / size) + 1e-9; };
  Perspective fit;
  glm::dvec3 axis = -lightPos;
  fit.cube = glm::length(axis) < 1e-9 * volume.diagonalWorld;
  double tanHalf = 0;
  if (!fit.cube) {
    fit.rotation = frameAlong(glm::normalize(axis));
    for (const auto& p : volume.cornersLocal) {
      glm::dvec3 q = fit.rotation * (p - lightPos);
      if (q.z <= 0.2 * glm::length(q)) { fit.cube = true; break; }
      tanHalf = std::max({tanHalf, std::abs(q.x / q.z), std::abs(q.y / q.z)});
    }
    fit.cube = fit.cube || tanHalf > 2.5;
  }
  fit.around = fit.cube;
  fit.size = fit.cube ? cubeFaceSize(quality) : quality.mapSize;
  fit.tanHalf = fit.cube ? 1.0 : withMargin(tanHalf, fit.size);
  if (fit.cube) fit.rotation = glm::dmat3(1.0);
  if (light.type != LightType::Spot) return fit;
  const double tanCone = std::tan(glm::radians(light.outerDeg)), coneAtFitSize = withMargin(tanCone, fit.size);
  if (!(coneAtFitSize <= 2.5 && (fit.cube || coneAtFitSize < fit.tanHalf))) return fit;
  int size = quality.mapSize;
  if (!quality.mapSizeGiven)
    size = std::clamp(int(std::ceil(fit.size * tanCone / fit.tanHalf)), Limits::kMinMapSize, fit.size);
  return Perspective{frameAlong(glm::normalize(light.direction)), withMargin(tanCone, size), size, false, true, fit.around};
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
    g.map.y = float(scene.quality.mapSize);
  } else {
    const Perspective fit = fitPerspective(light, volume, scene.quality);
    g.lightFromLocal = glm::mat4(glm::dmat4(fit.rotation) * glm::translate(glm::dmat4(1.0), -lightPos));
    double farthest = 0;
    for (const auto& p : volume.cornersLocal) farthest = std::max(farthest, glm::length(p - lightPos));
    g.map.w = float(farthest * (1 + 1e-3) + 1e-6 * volume.diagonalWorld);
    g.params.y = fit.cube ? 6.0f : 1.0f;
    g.params.z = 1;
    g.params.w = float(fit.tanHalf);
    g.map.y = float(fit.size);
  }
  g.localFromLight = glm::inverse(g.lightFromLocal);
}

}  // namespace

using namespace pass;

std::string lightMapKey(const std::string& volumeKey, const Scene& scene, int index, const GpuVolume& volume) {
  const Light& l = scene.lights.at(index);
  std::string key = volumeKey + "|grid=" + scene.grid;
  char buffer[512];
  auto v3 = [](const glm::dvec3& v) {
    char b[96];
    std::snprintf(b, sizeof b, "%.17g,%.17g,%.17g", v.x, v.y, v.z);
    return std::string(b);
  };
  // Colour and intensity are applied in the camera pass: not part of the map, nor is a spot's
  // cone unless its map is fitted to it (fitPerspective). A point or spot light's map is a
  // frustum or a cube, as the volume's box decides: both sizes.
  const Quality& q = scene.quality;
  const int cubeSize = l.type == LightType::Directional ? 0 : cubeFaceSize(q);
  std::snprintf(buffer, sizeof buffer, "|light=%d|sigma=%.17g|map=%s,%d,%d,%d,%d", int(l.type), scene.densityScale,
                mapKindName(q.map), q.mapSize, cubeSize, q.coefficients, q.lightSteps);
  key += buffer;
  key += l.type == LightType::Directional ? "|dir=" + v3(l.direction) : "|pos=" + v3(l.position);
  if (l.type == LightType::Spot && fitPerspective(l, volume, q).cone) {
    std::snprintf(buffer, sizeof buffer, "|cone=%.17g,", l.outerDeg);
    key += buffer + v3(l.direction);
  }
  for (const Solid& s : scene.solids) {
    std::snprintf(buffer, sizeof buffer, "|solid=%d,%.17g", int(s.type), s.radius);
    key += buffer + v3(s.a) + ";" + v3(s.b);
  }
  return key;
}

namespace {

// analyseLightMap for a slices map: per lit texel (its last slice, G, above 0), its slices in
// order (the camera pass blends them linearly, so between slices T lies between theirs); a
// range violation is a slice outside [0, G] or a knot before the one ahead of it.
MapReport analyseSlices(const LightMap& map) {
  const int size = int(map.projection.map.y), faces = int(map.projection.params.y);
  const int slices = map.coefficientCount;
  const std::size_t faceTexels = std::size_t(size) * size;
  std::vector<float> g(faceTexels * faces * slices), knots(faceTexels * kKnotLayers * faces * 4);
  glGetTextureImage(map.textures->attenuation.name(), 0, GL_RED, GL_FLOAT, GLsizei(g.size() * sizeof(float)), g.data());
  glGetTextureImage(map.textures->knots.name(), 0, GL_RGBA, GL_FLOAT, GLsizei(knots.size() * sizeof(float)), knots.data());
  checkGl("light map read-back");
  MapReport report;
  double riseSum = 0;
  for (int face = 0; face < faces; ++face)
    for (std::size_t texel = 0; texel < faceTexels; ++texel) {
      auto slice = [&](int k) { return double(g[std::size_t(face * slices + k) * faceTexels + texel]); };
      const double last = slice(slices - 1);
      if (!(last > 0)) continue;
      for (int k = 1; k <= kWarpSegments; ++k) {
        auto knot = [&](int i) { return knots[(std::size_t(kKnotLayers * face + i / 4) * faceTexels + texel) * 4 + i % 4]; };
        if (knot(k) < knot(k - 1)) ++report.rangeViolations;
      }
      double lowest = 1, rise = 0;
      for (int k = 0; k < slices; ++k) {
        const double level = slice(k);
        if (level < 0 || level > last) ++report.rangeViolations;
        const double t = std::exp(-level / (1 - std::min(level, 0.999)));
        rise = std::max(rise, t - lowest);
        lowest = std::min(lowest, t);
      }
      ++report.rays;
      report.samples += std::uint64_t(slices);
      report.maxRise = std::max(report.maxRise, rise);
      riseSum += rise;
    }
  report.meanRise = report.rays > 0 ? riseSum / double(report.rays) : 0.0;
  return report;
}

}  // namespace

MapReport analyseLightMap(const LightMap& map) {
  if (map.kind == MapKind::Slices) return analyseSlices(map);
  const int size = int(map.projection.map.y), faces = int(map.projection.params.y);
  const bool levels = map.kind == MapKind::Levels;
  const int perFace = mapLayersPerFace(map.kind, map.coefficientCount);
  const std::size_t layerFloats = std::size_t(size) * size * 4;
  std::vector<float> data(layerFloats * faces * perFace);
  glGetTextureImage(map.textures->attenuation.name(), 0, GL_RGBA, GL_FLOAT, GLsizei(data.size() * sizeof(float)), data.data());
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

// Levels (shaders/light_march.comp): the march, then the fill of empty texels' knots.
void Renderer::buildLevels(const GpuVolume& volume, const Scene& scene, LightMap& map, MapTextures& textures) const {
  const int size = int(map.projection.map.y), faces = int(map.projection.params.y);
  const int layers = faces * mapLayersPerFace(MapKind::Levels, scene.quality.coefficients);
  textures.attenuation = createTexture(GL_TEXTURE_2D_ARRAY);
  glTextureStorage3D(textures.attenuation.name(), 1, GL_RGBA16, size, size, layers);
  filterLinearClamped(textures.attenuation);
  GLuint program = lightProgram(volume, MapKind::Levels, scene.quality.coefficients);
  glUseProgram(program);
  setVolumeUniforms(program, volume, scene);
  set(program, "lightIndex", 0);
  set(program, "lightSteps", scene.quality.lightSteps);
  glBindImageTexture(0, textures.attenuation.name(), 0, GL_TRUE, 0, GL_READ_WRITE, GL_RGBA16);
  marchAndFill(program, size, faces);
  map.bytes = std::uint64_t(size) * size * faces * mapTexelBytes(map.kind, map.coefficientCount);
}

// Slices (shaders/light_march.comp with SLICES): the same march, then the fill of empty
// texels' ranges.
void Renderer::buildSlices(const GpuVolume& volume, const Scene& scene, LightMap& map, MapTextures& textures) const {
  const int size = int(map.projection.map.y), faces = int(map.projection.params.y);
  const int slices = scene.quality.coefficients;
  textures.attenuation = createTexture(GL_TEXTURE_3D);
  glTextureStorage3D(textures.attenuation.name(), 1, GL_R16, size, size, faces * mapLayersPerFace(MapKind::Slices, slices));
  filterLinearClamped(textures.attenuation);
  textures.knots = createTexture(GL_TEXTURE_2D_ARRAY);
  glTextureStorage3D(textures.knots.name(), 1, GL_RGBA32F, size, size, kKnotLayers * faces);
  filterLinearClamped(textures.knots);
  GLuint program = lightProgram(volume, MapKind::Slices, slices);
  glUseProgram(program);
  setVolumeUniforms(program, volume, scene);
  set(program, "lightIndex", 0);
  set(program, "lightSteps", scene.quality.lightSteps);
  glBindImageTexture(0, textures.knots.name(), 0, GL_TRUE, 0, GL_READ_WRITE, GL_RGBA32F);
  glBindImageTexture(1, textures.attenuation.name(), 0, GL_TRUE, 0, GL_READ_WRITE, GL_R16);
  marchAndFill(program, size, faces);
  map.bytes = std::uint64_t(size) * size * faces * mapTexelBytes(map.kind, map.coefficientCount);
}

// The seed's DCT (shaders/light_map.comp) with tuning.map's variant.
void Renderer::buildDct(const GpuVolume& volume, const Scene& scene, LightMap& map, MapTextures& textures) const {
  const int size = int(map.projection.map.y), faces = int(map.projection.params.y);
  const int layers = faces * mapLayersPerFace(MapKind::Dct, scene.quality.coefficients);
  textures.attenuation = createTexture(GL_TEXTURE_2D_ARRAY);
  glTextureStorage3D(textures.attenuation.name(), 1, GL_RGBA32F, size, size, layers);
  GLuint program = lightProgram(volume, MapKind::Dct, scene.quality.coefficients);
  glUseProgram(program);
  setVolumeUniforms(program, volume, scene);
  set(program, "lightIndex", 0);
  set(program, "lightSteps", scene.quality.lightSteps);
  set(program, "transmittanceBasis", map.basis == MapBasis::Transmittance ? 1 : 0);
  set(program, "cutAtTau", tuning.map.cut ? 1 : 0);
  set(program, "warp", tuning.map.warp ? 1 : 0);
  set(program, "windowMode", int(tuning.map.window));
  set(program, "monotoneTolerance", float(tuning.map.riseTolerance));
  glBindImageTexture(0, textures.attenuation.name(), 0, GL_TRUE, 0, GL_WRITE_ONLY, GL_RGBA32F);
  glDispatchCompute(groups(size, 8), groups(size, 8), GLuint(faces));
  glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
  map.bytes = std::uint64_t(size) * size * faces * mapTexelBytes(map.kind, map.coefficientCount);
}

void Renderer::fitMaps(const GpuVolume& volume, Scene& scene) const {
  if (scene.method != Method::Afm) return;
  const MapKind kind = scene.quality.map;
  long faces = 0;
  std::uint64_t size = 0;  // the largest face: the camera pass stacks every light's faces at it
  // A point or spot light inside or around the medium: the view sees the deep end of the maps'
  // rays close up. Not the camera: a map is the same for every camera, so a change of camera is
  // a cache hit (docs/API.md).
  bool inside = false;
  for (const Light& light : scene.lights) {
    if (light.dark()) continue;
    LightGpu g = lightBasics(light, volume);
    fitProjection(g, light, volume, scene);
    faces += long(g.params.y);
    size = std::max(size, std::uint64_t(g.map.y));
    inside = inside || (light.type != LightType::Directional && fitPerspective(light, volume, scene.quality).around);
  }
  const std::uint64_t solidBytes = scene.solids.empty() ? 0 : 4;
  auto bytesAt = [&](int values) { return std::uint64_t(faces) * size * size * (mapTexelBytes(kind, values) + solidBytes); };
  GLint most = 0;
  glGetIntegerv(kind == MapKind::Slices ? GL_MAX_3D_TEXTURE_SIZE : GL_MAX_ARRAY_TEXTURE_LAYERS, &most);
  // Slices whose count the scene left to the renderer: with a light inside, the preset's count
  // for it as far as the bytes allow; then as many as fit the layers.
  int& slices = scene.quality.coefficients;
  if (kind == MapKind::Slices && !scene.quality.coefficientsGiven) {
    for (int more = inside ? insideSliceCount(scene.quality) : 0; more > slices; more -= 4)
      if (bytesAt(more) <= Limits::kMaxMapBytes && validSliceCount(more)) {
        slices = more;
        break;
      }
    while (slices > Limits::kMinCoefficients && (faces * slices > most || !validSliceCount(slices))) slices -= 4;
  }
  const long total = faces * mapLayersPerFace(kind, scene.quality.coefficients);
  const std::uint64_t bytes = bytesAt(scene.quality.coefficients);
  if (bytes > Limits::kMaxMapBytes)
    throw Error(ErrorCode::InvalidScene, "quality.map_size",
                "the light maps would take " + std::to_string(bytes >> 20) + " MiB, more than the " +
                    std::to_string(Limits::kMaxMapBytes >> 20) +
                    " MiB limit (a point or spot light inside or around the volume has a cube map of 6 faces): "
                    "lower quality.map_size or quality.coefficients, or use fewer such lights");
  if (total > most) throw tooManyMapLayers(total, most);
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

  const int size = int(map.projection.map.y), faces = int(map.projection.params.y);
  Buffer lights;
  bindLights({map.projection}, lights);
  Buffer solids = solidsBuffer(scene, volume);

  auto textures = std::make_shared<MapTextures>();
  map.textures = textures;
  Stopwatch lightClock;
  if (map.kind == MapKind::Levels) buildLevels(volume, scene, map, *textures);
  else if (map.kind == MapKind::Slices) buildSlices(volume, scene, map, *textures);
  else buildDct(volume, scene, map, *textures);
  glFinish();
  times.add("light_map_" + std::to_string(index), lightClock.ms());

  if (!scene.solids.empty()) {
    Stopwatch shadowClock;
    textures->shadow = createTexture(GL_TEXTURE_2D_ARRAY);
    glTextureStorage3D(textures->shadow.name(), 1, GL_R32F, size, size, faces);
    glTextureParameteri(textures->shadow.name(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(textures->shadow.name(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    GLuint program = programs_->shadow.name();
    glUseProgram(program);
    setVolumeUniforms(program, volume, scene);
    set(program, "lightIndex", 0);
    set(program, "solidCount", int(scene.solids.size()));
    glBindImageTexture(0, textures->shadow.name(), 0, GL_TRUE, 0, GL_WRITE_ONLY, GL_R32F);
    glDispatchCompute(groups(size, 8), groups(size, 8), GLuint(faces));
    glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
    glFinish();
    times.add("shadow_map_" + std::to_string(index), shadowClock.ms());
    map.bytes += std::uint64_t(size) * size * faces * 4;
  }
  checkGl("light map pass");
  return map;
}

}  // namespace haze
