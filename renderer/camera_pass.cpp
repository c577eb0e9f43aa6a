// The camera pass (shaders/camera.comp): each pixel's view ray through solids and the medium,
// lit through the light maps (afm) or by light marches (dual), in chunks and tiles.
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "blackbody.h"
#include "error.h"
#include "passes.h"

namespace haze {
namespace {

using namespace pass;

// Copies the layers of `parts` (same format), one part after another, into `stacked`, a 2D
// array (or 3D texture, as `target` says) as wide and high as the largest part: a smaller
// part (a cube map's faces beside a sun's map, cubeFaceSize) fills the corner of its layers
// from texel (0, 0), which the camera pass's lookups keep to (camera.comp, stackCoord). Its
// storage is kept when it already has their size and format: on llvmpipe allocating is most of
// the cost (131 of 134 ms for two `preview` suns' slices; the copy into kept storage, 2 ms).
void stackInto(Texture& stacked, const std::vector<const Texture*>& parts, GLenum target = GL_TEXTURE_2D_ARRAY) {
  auto level0 = [](const Texture& t, GLenum parameter) {
    GLint value = 0;
    glGetTextureLevelParameteriv(t.name(), 0, parameter, &value);
    return value;
  };
  const GLint format = level0(*parts[0], GL_TEXTURE_INTERNAL_FORMAT);
  GLint width = 0, height = 0, total = 0;
  std::vector<glm::ivec3> sizes;  // each part's width, height and layers
  for (const Texture* part : parts) {
    const glm::ivec3& size = sizes.emplace_back(level0(*part, GL_TEXTURE_WIDTH), level0(*part, GL_TEXTURE_HEIGHT),
                                                level0(*part, GL_TEXTURE_DEPTH));
    width = std::max(width, size.x);
    height = std::max(height, size.y);
    total += size.z;
  }
  GLint maxLayers = 0;
  glGetIntegerv(target == GL_TEXTURE_3D ? GL_MAX_3D_TEXTURE_SIZE : GL_MAX_ARRAY_TEXTURE_LAYERS, &maxLayers);
  if (total > maxLayers) throw tooManyMapLayers(total, maxLayers);  // fitMaps refuses it sooner
  GLint stackedTarget = 0;
  if (stacked) glGetTextureParameteriv(stacked.name(), GL_TEXTURE_TARGET, &stackedTarget);
  const bool fits = stacked && GLenum(stackedTarget) == target && level0(stacked, GL_TEXTURE_WIDTH) == width &&
                    level0(stacked, GL_TEXTURE_HEIGHT) == height && level0(stacked, GL_TEXTURE_DEPTH) == total &&
                    level0(stacked, GL_TEXTURE_INTERNAL_FORMAT) == format;
  if (!fits) {
    stacked = Texture{};  // the old storage goes before the new one takes its memory
    stacked = createTexture(target);
    glTextureStorage3D(stacked.name(), 1, GLenum(format), width, height, total);
    for (GLenum parameter :
         {GL_TEXTURE_MIN_FILTER, GL_TEXTURE_MAG_FILTER, GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R}) {
      GLint value = 0;
      glGetTextureParameteriv(parts[0]->name(), parameter, &value);
      glTextureParameteri(stacked.name(), parameter, value);
    }
  }
  for (std::size_t i = 0, layer = 0; i < parts.size(); layer += std::size_t(sizes[i].z), ++i)
    glCopyImageSubData(parts[i]->name(), target, 0, 0, 0, 0, stacked.name(), target, 0, 0, 0, GLint(layer), sizes[i].x,
                       sizes[i].y, sizes[i].z);
}

// The map textures the camera pass binds: one light's own, or every light's layers stacked in
// `cache`, copied only when the maps differ from those of the last render of several lights.
// (A dynamically indexed array of samplers, one a light, cost llvmpipe a third of the camera
// pass even in programs that never read a map; indexed in loops unrolled per light count, it
// shaded blocks of the smoke scene's pixels from the wrong light's map:
// Lights.SeveralLightsRenderAsTheSumOfEachAlone.)
const MapTextures& boundMaps(MapStack& cache, const std::vector<const LightMap*>& maps, bool shadows) {
  if (maps.size() == 1) {
    cache = MapStack{};  // a render of one light frees the kept stack
    return *maps[0]->textures;
  }
  bool same = cache.shadows == shadows && cache.sources.size() == maps.size();
  for (std::size_t i = 0; same && i < maps.size(); ++i) same = cache.sources[i].lock() == maps[i]->textures;
  if (same) return cache.stacked;
  auto parts = [&maps](Texture MapTextures::*member) {
    std::vector<const Texture*> out;
    for (const LightMap* map : maps) out.push_back(&(*map->textures.*member));
    return out;
  };
  cache.sources.clear();  // until the copies below are done
  const bool slices = maps[0]->kind == MapKind::Slices;
  stackInto(cache.stacked.attenuation, parts(&MapTextures::attenuation), slices ? GL_TEXTURE_3D : GL_TEXTURE_2D_ARRAY);
  if (slices) stackInto(cache.stacked.knots, parts(&MapTextures::knots));
  else cache.stacked.knots = Texture{};
  if (shadows) stackInto(cache.stacked.shadow, parts(&MapTextures::shadow));
  else cache.stacked.shadow = Texture{};
  for (const LightMap* map : maps) cache.sources.push_back(map->textures);
  cache.shadows = shadows;
  return cache.stacked;
}

// The widest part, in radians, of a view step's angle seen from a point or spot light that
// pointLightStep (camera.comp) integrates with one 3-point Gauss rule: a fifth of a radian,
// half the width of a Henyey-Greenstein peak (about 1 - |g|), half a soft spot's edge (outer -
// inner half-angle), and no less than kMinAngularPart. A hard edge sets none: the step is cut
// to the angles inside the cone (hardConeArc), where the cone is 1.
constexpr double kMinAngularPart = 0.02;
double angularPart(const Scene& scene) {
  double part = std::min(0.2, 0.5 * (1 - std::abs(scene.anisotropy)));
  for (const Light& light : scene.lights)
    if (light.type == LightType::Spot && light.outerDeg > light.innerDeg)
      part = std::min(part, 0.5 * glm::radians(light.outerDeg - light.innerDeg));
  return std::max(part, kMinAngularPart);
}

// The first march bounds what it left out of each pixel (camera.comp, leftOut): the light
// gathered through lookups past a map's cut and on steps a shadow's edge crosses, and what an
// early stop adds behind the medium. The pixels with the largest bounds are marched again (the
// REFINE pass: their tails marched too, each lookup adding a light march, all lights at once, a
// shadow's edge across a step found by bisection, and the rest of each ray while it could add
// stopBelow), until the bounds left amount to at most a thousandth of the image's mean as
// relative RMSE: those above `above`, none where all fit. The mean is taken at its least, each
// pixel less its bound, since a pixel that left much out may be far too bright.
struct Refinement {
  bool needed = false;
  float above = 0, stopBelow = 0;
};

// From the row sums of shaders/left_out.comp (the bounds squared, what the pixels are at
// least); the bounds themselves are read back only where some pixels need refining.
Refinement refinementOf(const Texture& leftOut, int width, int height, const std::vector<glm::vec2>& rowSums) {
  double squares = 0, atLeast = 0;
  for (const glm::vec2& row : rowSums) {
    squares += row.x;
    atLeast += row.y;
  }
  const double pixels = double(width) * height, mean = atLeast / pixels;
  const double budget = 1e-6 * mean * mean * pixels;  // (1e-3 mean)^2 per pixel, for the bounds squared
  Refinement r;
  r.stopBelow = float(1e-4 * mean);
  if (squares <= budget) return r;
  r.needed = true;
  std::vector<float> texels(std::size_t(width) * height);  // camera.comp's leftOutImage
  glGetTextureImage(leftOut.name(), 0, GL_RED, GL_FLOAT, GLsizei(texels.size() * sizeof(float)), texels.data());
  std::vector<float> bounds;
  for (float t : texels)
    if (t > 0) bounds.push_back(t);
  std::sort(bounds.begin(), bounds.end());
  squares = 0;  // of the bounds up to `above`, which stay within the budget
  for (float b : bounds) {
    squares += double(b) * b;
    if (squares > budget) break;
    r.above = b;
  }
  return r;
}

}  // namespace

using namespace pass;

Image Renderer::render(const GpuVolume& volume, const Scene& scene, const std::vector<const LightMap*>& maps,
                       PassTimes& times) const {
  const bool afm = scene.method == Method::Afm;
  // Caller mistakes: one map per light (none for a dark one), built for this scene's map parameters.
  assert(!afm || maps.size() == scene.lights.size());
  // Dark lights add nothing: the march goes on without them, as if the scene had none.
  if (std::any_of(scene.lights.begin(), scene.lights.end(), [](const Light& l) { return l.dark(); })) {
    Scene lit = scene;
    lit.lights.clear();
    std::vector<const LightMap*> litMaps;
    for (std::size_t i = 0; i < scene.lights.size(); ++i) {
      if (scene.lights[i].dark()) continue;
      lit.lights.push_back(scene.lights[i]);
      if (afm) litMaps.push_back(maps[i]);
    }
    return render(volume, lit, litMaps, times);
  }
  assert(!afm || std::all_of(maps.begin(), maps.end(), [&](const LightMap* map) {
           return map && map->coefficientCount == scene.quality.coefficients && map->kind == scene.quality.map;
         }));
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
  // Every light's map layers in one array, and their shadow layers in another (boundMaps).
  if (afm && !maps.empty()) {
    const MapTextures& bound = boundMaps(programs_->mapStack, maps, !scene.solids.empty());
    glBindTextureUnit(kLightMapUnit, bound.attenuation.name());
    if (scene.quality.map == MapKind::Slices) glBindTextureUnit(kLightKnotsUnit, bound.knots.name());
    if (!scene.solids.empty()) glBindTextureUnit(kShadowMapUnit, bound.shadow.name());
  }
  // Emission: only where the scene asks for it and the volume carries the grid.
  // The caller loads the volume with the scene's emission grid (loadVolume's emissionGrid).
  assert(!scene.emission || volume.empty || volume.emits);
  const bool emits = scene.emission && volume.emits;
  // The largest emitted radiance a unit length, at the grid's largest value (restBound).
  double emissionBound = 0;
  if (emits && scene.emission->mode == EmissionMode::Color) {
    const glm::dvec3 c = scene.emission->color * scene.emission->intensity;
    emissionBound = std::max({c.r, c.g, c.b}) * volume.maxEmission;
  } else if (emits) {
    const glm::dvec3 c = blackbodyEmission(scene.emission->temperatureScale * volume.maxEmission);
    emissionBound = std::max({c.r, c.g, c.b, 0.0}) * scene.emission->intensity;
  }
  // The uniforms of a camera program: the first march's, and the refining pass's (camera.comp,
  // REFINE) where it runs.
  auto setUniforms = [&](GLuint program) {
    glUseProgram(program);
    setVolumeUniforms(program, volume, scene);
    glm::dvec3 right = glm::cross(camera.forward, camera.up);
    set(program, "cameraPosition", glm::vec3(camera.position - volume.originWorld));
    set(program, "cameraForward", glm::vec3(camera.forward));
    set(program, "cameraRight", glm::vec3(right));
    set(program, "cameraUp", glm::vec3(camera.up));
    set(program, "tanHalfFovY", float(std::tan(glm::radians(camera.fovYDeg) * 0.5)));
    set(program, "imageSize", glm::ivec2(width, height));
    set(program, "solidCount", int(scene.solids.size()));
    set(program, "albedo", glm::vec3(scene.albedo));
    set(program, "anisotropy", float(scene.anisotropy));
    set(program, "angularPart", float(angularPart(scene)));
    set(program, "background", glm::vec3(scene.background));
    set(program, "transparent", scene.output.transparent ? 1 : 0);
    set(program, "viewStepWorld", float(volume.diagonalWorld / scene.quality.viewSteps));
    set(program, "lightStepWorld", float(volume.diagonalWorld / scene.quality.lightSteps));
    set(program, "minStepWorld", float(1e-6 * volume.diagonalWorld));
    set(program, "skipEmpty", tuning.skipEmpty ? 1 : 0);
    set(program, "earlyStop", tuning.earlyStop ? 1 : 0);
    set(program, "emissionMode", !emits ? 0 : scene.emission->mode == EmissionMode::Color ? 1 : 2);
    set(program, "emissionScale", emits && scene.emission->mode == EmissionMode::Color
                                      ? glm::vec3(scene.emission->color * scene.emission->intensity)
                                      : glm::vec3(emits ? float(scene.emission->intensity) : 0.0f));
    set(program, "temperatureScale", emits ? float(scene.emission->temperatureScale) : 0.0f);
    if (emits && volume.emissionTexFromVoxel) set(program, "emissionTexFromVoxel", glm::mat4(*volume.emissionTexFromVoxel));
    set(program, "emissionBound", float(emissionBound));
  };
  glBindTextureUnit(kEmissionUnit, (emits ? volume.textures->emission : volume.textures->density).name());
  glBindTextureUnit(kEmissionUnit + 1, programs_->blackbody.name());
  std::uint32_t zeroCounts[12] = {};  // camera.comp's Counts: six 64-bit counts as (low, high)
  Buffer counts = createBuffer(sizeof zeroCounts, zeroCounts);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, counts.name());
  glBindImageTexture(0, target.name(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA32F);
  std::vector<Texture> marchState;
  for (GLuint unit = 1; unit <= 5; ++unit) {  // the last: leftOutImage
    marchState.push_back(createTexture(GL_TEXTURE_2D));
    glTextureStorage2D(marchState.back().name(), 1, GL_RGBA32F, width, height);
    glBindImageTexture(unit, marchState.back().name(), 0, GL_FALSE, 0, GL_READ_WRITE, GL_RGBA32F);
  }

  // Chunks of the march per dispatch, so no invocation runs more than kLoopBudget loop
  // iterations (llvmpipe stops a shader's loops after 65535 in all; see camera.comp).
  constexpr long kLoopBudget = 32768;
  const long lightLoops = long(scene.lights.size()), solidLoops = long(scene.solids.size());
  // Loops per light lookup, counted as if none unrolled: the levels search runs over every
  // layer and channel; the slices' warp over its knot layers; the DCT's series, 6. Point
  // lights add the 3-node quadrature. An afm iteration also loops twice over its sub-steps
  // (Quality::samplesPerLookup), the second time over every light.
  const long layers = scene.quality.coefficients / 4;
  const MapKind kind = scene.quality.map;
  const long lookupLoops = kind == MapKind::Dct ? 6 : kind == MapKind::Slices ? kKnotLayers : 2 + 5 * layers;
  // A dual light march from a dense block first doubles its step up to 24 times (camera.comp).
  const long subSteps = scene.quality.samplesPerLookup;
  const long lightStepLoops = (scene.quality.lightSteps + 5) / 4;  // a light march, four samples a loop
  const long perStep = afm ? 1 + 2 * subSteps + lightLoops * (lookupLoops + 4 + solidLoops + subSteps)
                           : 1 + 2 * lightLoops * (lightStepLoops + 24 + solidLoops + 2);
  // The angular parts of the steps near a point light add at most 3 (pi / kMinAngularPart + 1)
  // loops a ray in all: the step angles of a ray sum to at most pi.
  const long pointLights = long(std::count_if(scene.lights.begin(), scene.lights.end(),
                                              [](const Light& l) { return l.type != LightType::Directional; }));
  const long angularLoops = pointLights * 3 * (long(std::ceil(M_PI / kMinAngularPart)) + 1);
  // Each iteration advances >= half a step, but for the retries of optically thick steps and
  // the doublings after them (camera.comp), where a ray dies within a few, and in dual the
  // iterations that start a run of lit steps, at most one for each empty block or unlit step
  // before it.
  // Steps capped by optical depth (RenderTuning::viewStepOpticalDepth) may take many more.
  const int maxIterations = (3 * scene.quality.viewSteps + 80) * (tuning.viewStepOpticalDepth > 0 ? 16 : 1);
  // Tiles keep each dispatch short (GPU watchdogs) and let llvmpipe spread them over cores.
  constexpr int kTile = 64;
  auto march = [&](GLuint program, long loopsPerStep) {
    setUniforms(program);
    // The first chunk also reads each light's depth where the ray enters, before its steps.
    const int chunkIterations = int(std::max(1L, (kLoopBudget - angularLoops - loopsPerStep) / loopsPerStep));
    const int chunks = (maxIterations + chunkIterations - 1) / chunkIterations;
    set(program, "chunkIterations", chunkIterations);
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
  };
  march(cameraProgram(volume, scene, false), perStep);
  if (tuning.refine) {
    glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT | GL_BUFFER_UPDATE_BARRIER_BIT);
    std::vector<glm::vec2> rowSums(static_cast<std::size_t>(height));
    Buffer sums = createBuffer(GLsizeiptr(rowSums.size() * sizeof(glm::vec2)), nullptr);
    const GLuint reduce = program("left_out.comp", "");
    glUseProgram(reduce);
    set(reduce, "imageSize", glm::ivec2(width, height));
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, sums.name());
    glDispatchCompute(groups(height, 64), 1, 1);
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    glGetNamedBufferSubData(sums.name(), 0, GLsizeiptr(rowSums.size() * sizeof(glm::vec2)), rowSums.data());
    const Refinement refinement = refinementOf(marchState[4], width, height, rowSums);
    if (refinement.needed) {
      const GLuint refine = cameraProgram(volume, scene, true);
      set(refine, "refineAbove", refinement.above);
      set(refine, "stopBelow", refinement.stopBelow);
      march(refine, perStep + (afm && kind != MapKind::Dct ? lightStepLoops + 1 : 0));
    }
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
  std::uint32_t c[12];
  glGetNamedBufferSubData(counts.name(), 0, sizeof c, c);
  auto count = [&c](int i) { return std::uint64_t(c[i]) | std::uint64_t(c[i + 1]) << 32; };
  times.march = {std::uint64_t(width) * height, count(0), count(2), count(4), count(6), count(8), count(10)};
  checkGl("camera pass");
  times.add("readback", readClock.ms());
  return image;
}

}  // namespace haze
