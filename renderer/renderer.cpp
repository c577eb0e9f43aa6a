// The renderer's programs and its entry points; the passes are in volume_upload.cpp,
// light_map.cpp and camera_pass.cpp (see passes.h). Shader side: shaders/*.comp.
#include "renderer.h"

#include <algorithm>
#include <cstdio>
#include <tuple>

#include "blackbody.h"
#include "error.h"
#include "passes.h"

namespace haze {
namespace {

using namespace pass;

// A float literal for GLSL that keeps the value's digits (std::to_string prints 6 decimals).
std::string glslFloat(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9e", value);
  return text;
}

}  // namespace

using namespace pass;

double PassTimes::total() const {
  double sum = 0;
  for (const auto& [name, ms] : ms) sum += ms;
  return sum;
}

Renderer::Renderer() : programs_(std::make_unique<Programs>()) {
  GLint units = 0;
  glGetIntegerv(GL_MAX_COMPUTE_TEXTURE_IMAGE_UNITS, &units);
  if (units < kTextureUnits)
    throw Error(ErrorCode::GpuUnavailable, "", "the GL implementation offers " + std::to_string(units) +
                                                   " compute texture units; Haze needs " + std::to_string(kTextureUnits));
  std::string& defines = programs_->defines;
  defines = "#define BLOCK " + std::to_string(kBlock) + "\n#define MAX_LIGHTS " + std::to_string(kMaxLights) +
             "\n#define MAX_SOLIDS " + std::to_string(Limits::kMaxSolids) +
             "\n#define LIGHT_MAP_BINDING " + std::to_string(kLightMapUnit) +
             "\n#define SHADOW_MAP_BINDING " + std::to_string(kShadowMapUnit) +
             "\n#define LIGHT_KNOTS_BINDING " + std::to_string(kLightKnotsUnit) +
             "\n#define WARP_SEGMENTS " + std::to_string(kWarpSegments) +
             "\n#define EMISSION_BINDING " + std::to_string(kEmissionUnit) +
             "\n#define BLACKBODY_BINDING " + std::to_string(kEmissionUnit + 1) +
             "\n#define BLACKBODY_MIN " + std::to_string(kBlackbodyMinKelvin) +
             "\n#define BLACKBODY_MAX " + std::to_string(kBlackbodyMaxKelvin) +
             "\n#define BLACKBODY_SCALE " + glslFloat(kBlackbodyScale) + "\n";
  std::vector<glm::vec4> colours(1024);  // 11 K apart: finer than the measured table (25 K below 2000 K)
  for (std::size_t i = 0; i < colours.size(); ++i)
    colours[i] = glm::vec4(glm::vec3(blackbodyColor(kBlackbodyMinKelvin + (kBlackbodyMaxKelvin - kBlackbodyMinKelvin) *
                                                                            double(i) / double(colours.size() - 1))),
                           1.0f);
  Texture& blackbody = programs_->blackbody;
  blackbody = createTexture(GL_TEXTURE_1D);
  glTextureStorage1D(blackbody.name(), 1, GL_RGBA32F, GLsizei(colours.size()));
  glTextureSubImage1D(blackbody.name(), 0, 0, GLsizei(colours.size()), GL_RGBA, GL_FLOAT, colours.data());
  glTextureParameteri(blackbody.name(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTextureParameteri(blackbody.name(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(blackbody.name(), GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  programs_->shadow = buildComputeProgram("shadow_map.comp", defines);
}

Renderer::~Renderer() = default;

namespace {
// The defines that size a map's programs: CHANNELS for levels, COEFFICIENTS for the DCT,
// SLICES for slices.
std::string mapDefines(MapKind kind, int coefficients) {
  const char* name = kind == MapKind::Levels ? "CHANNELS" : kind == MapKind::Dct ? "COEFFICIENTS" : "SLICES";
  return std::string("#define ") + name + " " + std::to_string(coefficients) + "\n";
}
std::string layoutDefines(const GpuVolume& volume) { return volume.sparse ? "#define SPARSE 1\n" : ""; }
}  // namespace

unsigned Renderer::program(const char* file, const std::string& defines) const {
  auto [it, added] = programs_->compiled.try_emplace(std::string(file) + "\n" + defines);
  if (added) it->second = buildComputeProgram(file, programs_->defines + defines);
  return it->second.name();
}

unsigned Renderer::lightProgram(const GpuVolume& volume, MapKind kind, int coefficients) const {
  return program(kind == MapKind::Dct ? "light_map.comp" : "light_march.comp",
                 layoutDefines(volume) + mapDefines(kind, coefficients));
}

// The camera pass leaves out, at compile time, what the scene does not need: llvmpipe runs
// both sides of every branch under a mask, so code a scene never takes (emission, the point
// lights' integration or, in an isotropic medium without spot lights, its quadrature, a hard
// spot's cut of a step to its cone, the solids' shadow lookups) would cost it on every step
// anyway. The
// light count is fixed too, so the loops over lights unroll.
unsigned Renderer::cameraProgram(const GpuVolume& volume, const Scene& scene, bool refine) const {
  std::string defines = layoutDefines(volume) + (scene.method == Method::Afm
                                                     ? "#define METHOD_AFM 1\n" + mapDefines(scene.quality.map, scene.quality.coefficients) +
                                                           "#define SAMPLES_PER_LOOKUP " + std::to_string(scene.quality.samplesPerLookup) + "\n"
                                                     : std::string("#define METHOD_DUAL 1\n"));
  defines += "#define LIGHT_COUNT " + std::to_string(scene.lights.size()) + "\n";
  if (scene.emission && volume.emits) defines += "#define EMISSION 1\n";
  if (scene.emission && volume.emits && volume.emissionTexFromVoxel) defines += "#define EMISSION_LATTICE 1\n";
  if (std::any_of(scene.lights.begin(), scene.lights.end(), [](const Light& l) { return l.type != LightType::Directional; }))
    defines += "#define LOCAL_LIGHTS 1\n";
  if (scene.anisotropy == 0 && std::none_of(scene.lights.begin(), scene.lights.end(), [](const Light& l) { return l.type == LightType::Spot; }))
    defines += "#define ISOTROPIC_POINTS 1\n";  // a point light's step needs no quadrature
  if (std::any_of(scene.lights.begin(), scene.lights.end(), [](const Light& l) { return l.type == LightType::Spot && l.innerDeg >= l.outerDeg; }))
    defines += "#define HARD_SPOTS 1\n";  // a step is cut to the angles inside a hard cone
  if (!scene.solids.empty()) defines += "#define SOLIDS 1\n";
  if (refine) defines += "#define REFINE 1\n";
  if (tuning.mapLookup != MapLookup::Map) defines += "#define MAP_STAND_IN " + std::to_string(int(tuning.mapLookup)) + "\n";
  if (tuning.viewStepOpticalDepth > 0) defines += "#define STEP_OPTICAL_DEPTH " + glslFloat(tuning.viewStepOpticalDepth) + "\n";
  return program("camera.comp", defines);
}

void Renderer::clearErrors() const {
  while (glGetError() != GL_NO_ERROR) {
  }
}

Image Renderer::renderScene(const GpuVolume& volume, const Scene& requested, PassTimes& times,
                            const std::vector<const GpuVolume*>& mapVolumes) const {
  Scene scene = requested;
  fitMaps(volume, scene);
  std::vector<LightMap> maps;
  std::vector<const LightMap*> pointers;
  if (scene.method == Method::Afm) {
    maps.reserve(scene.lights.size());  // pointers into it stay valid
    for (std::size_t i = 0; i < scene.lights.size(); ++i) {
      if (scene.lights[i].dark()) {
        pointers.push_back(nullptr);
        continue;
      }
      maps.push_back(buildLightMap(i < mapVolumes.size() ? *mapVolumes[i] : volume, scene, int(i), times));
      pointers.push_back(&maps.back());
    }
  }
  return render(volume, scene, pointers, times);
}

}  // namespace haze
