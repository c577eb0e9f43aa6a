// The scene of ../shared/SPEC.md §2 as typed values, and its strict JSON reader.
#pragma once

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json_fwd.hpp>

namespace haze {

// Documented limits (docs/SCENE.md); values beyond them are refused, naming the field.
struct Limits {
  static constexpr int kMaxImageSide = 8192;
  static constexpr long kMaxPixels = 4096L * 4096L;
  static constexpr int kMinMapSize = 16, kMaxMapSize = 2048;
  // The values a map texel stores: up to kMaxSlices with the slices map, whose count follows
  // the light steps (one slice every 8 of them at the most steps), kMaxCoefficients with the
  // levels and DCT maps.
  static constexpr int kMinCoefficients = 4, kMaxCoefficients = 128, kMaxSlices = 512;
  static constexpr int kMaxSteps = 4096;
  static constexpr int kMaxSamplesPerLookup = 8;
  static constexpr int kMaxLights = 8;
  static constexpr int kMaxSolids = 32;
  // GPU memory of all light maps (and shadow maps) of one render: a scene beyond it is refused,
  // naming quality.map_size. A map size the scene leaves out stays within a quarter of it.
  static constexpr std::uint64_t kMaxMapBytes = std::uint64_t(4) << 30;
  // Positions and points, per coordinate: far beyond any scene, yet their differences and
  // lengths stay finite in double precision.
  static constexpr double kMaxCoordinate = 1e15;
};

struct Camera {
  glm::dvec3 position{0, 0, 3};
  glm::dvec3 forward{0, 0, -1};  // unit
  glm::dvec3 up{0, 1, 0};        // unit, orthogonal to forward
  double fovYDeg = 40;
};

enum class LightType { Directional, Point, Spot };

struct Light {
  LightType type = LightType::Directional;
  glm::dvec3 direction{0, -1, 0};  // unit; the direction the light travels (spot: its axis)
  glm::dvec3 position{0};
  glm::dvec3 color{1};
  double intensity = 1;
  double innerDeg = 20, outerDeg = 30;  // spot half-angles

  // Whether it lights nothing (colour times intensity 0 in every channel, as a light turned
  // off): renders leave it out, building no map for it and reading none.
  bool dark() const { return glm::all(glm::equal(color * intensity, glm::dvec3(0))); }
};

enum class SolidType { Plane, Box, Sphere };

struct Solid {
  SolidType type = SolidType::Plane;
  glm::dvec3 a{0};  // plane: point; box: min; sphere: centre
  glm::dvec3 b{0};  // plane: unit normal; box: max
  double radius = 0;
  glm::dvec3 albedo{0.5};
};

// How each AFM texel stores its light ray's attenuation (docs/RENDERING.md; chosen in
// docs/STABILITY.md). `coefficients` is the number of values stored per texel either way.
enum class MapKind {
  Levels,  // depths where transmittance crosses fixed fractions of its range (16-bit values)
  Dct,     // the seed's cosine series of optical depth (32-bit values)
  Slices,  // the absorbed fraction at equal depth steps between Kstart and Kend (16-bit values)
};
constexpr MapKind kMapKinds[] = {MapKind::Levels, MapKind::Slices, MapKind::Dct};

// The slices map's depth warp: kWarpSegments + 1 knots (shaders/slices.glsl), four to an RGBA
// layer.
constexpr int kWarpSegments = 7;
constexpr int kKnotLayers = (kWarpSegments + 1) / 4;
static_assert((kWarpSegments + 1) % 4 == 0, "the knots K_0 .. K_W fill whole RGBA layers");
// A count of slices that the slices map takes when it chooses its own: a multiple of 4 whose
// S - 1 is no multiple of the warp segments, which would put slices on the knots
// (docs/RENDERING.md, "Slices": 64 measured 0.98% where 60 measured 0.75%).
constexpr bool validSliceCount(int s) { return s % 4 == 0 && (s - 1) % kWarpSegments != 0; }

// Values come from qualityPreset, the one table of presets.
struct Quality {
  static constexpr int kAutoLevel = -1;
  static constexpr int kMaxLevel = 8;  // 256x the file's voxel edge
  std::string preset;
  int mapSize = 0;  // a scene that gives no map_size gets at least its view steps (parseScene)
  int coefficients = 0;
  int lightSteps = 0;
  int viewSteps = 0;
  MapKind map = MapKind::Slices;
  // The volume's level of detail (level_of_detail.h): kAutoLevel picks the coarsest level whose
  // voxels still fit `pixelVoxels` times across a pixel's footprint where the view meets the box.
  int lod = kAutoLevel;
  double pixelVoxels = 1;
  // afm: view samples per light lookup. Each light is read once every samplesPerLookup view
  // steps, its optical depth linear between reads (shaders/camera.comp, SUBSTEPS); dual
  // marches toward the light at every view sample.
  int samplesPerLookup = 1;
  // The preset's face size for cube maps (point and spot lights inside or around the volume):
  // cubeFaceSize. 0: mapSize.
  int cubeMapSize = 0;
  // The preset's slice count for a scene with a point or spot light inside or around the
  // volume, if the scene leaves `coefficients` out (insideSliceCount). 0: coefficients.
  int slicesInside = 0;
  // The scene named `coefficients`: a count that does not fit one render is refused, not
  // lowered (Renderer::fitMaps).
  bool coefficientsGiven = false;
  // The scene named `map_size`: every map takes it, cube maps too (cubeFaceSize).
  bool mapSizeGiven = false;
};

// The light lookups a view ray takes across the box's diagonal: view steps over samples per lookup.
int lookupsPerDiagonal(const Quality& q);
// The face size of a cube map (a point or spot light inside or around the volume; other maps
// take mapSize): a named map_size as it is, else the preset's cube size, no coarser than the
// lookups' spacing (as mapSizeForSteps) nor finer than mapSize. A point light's light falls as
// 1 / r^2, so the view mostly sees it near the light, where a face's texels (2r / size at
// distance r) are small; the presets' cube sizes were chosen by measurement
// (docs/ERROR_VS_TIME.md, "Cube maps").
int cubeFaceSize(const Quality& q);
// The slices of a scene that leaves `coefficients` out and has a point or spot light inside or
// around the volume (Renderer::fitMaps): the preset's count for it or one every 4 light steps,
// twice the others'. Such a light is seen through the deep end of its map rays, where a slice's
// error is largest (docs/ERROR_VS_TIME.md, "Slices for a light inside").
int insideSliceCount(const Quality& q);

// Returns the preset's values; throws Error(InvalidScene) naming `field` for an unknown name.
Quality qualityPreset(const std::string& name, const std::string& field = "quality");
const char* mapKindName(MapKind kind);
// The GPU bytes of one texel of one map face of `kind`, as renderer/light_map.cpp allocates
// them, its shadow map's left out.
std::uint64_t mapTexelBytes(MapKind kind, int coefficients);
// The kind mapKindName names `name`, if any.
std::optional<MapKind> mapKindFromName(const std::string& name);

// SPEC §1's emission: a second grid of the same file makes the medium emit radiance per unit
// length j(x), seen along the view ray only.
enum class EmissionMode {
  Color,      // j = color * intensity * e(x)
  Blackbody,  // j = intensity * B(temperature_scale * e(x)), B as Blender computes it (blackbody.h)
};
struct Emission {
  std::string grid;
  EmissionMode mode = EmissionMode::Color;
  glm::dvec3 color{1};
  double intensity = 1;
  double temperatureScale = 1;  // kelvin per unit of the grid's value
};

enum class Method { Afm, Dual };

struct Output {
  int width = 640, height = 360;
  std::string format = "png";  // "png" or "exr"
  double exposure = 0;
  bool transparent = false;
  bool half = false;  // exr only: half floats instead of 32-bit floats
};

// The light a scene without a "lights" key gets: the SPEC example's sun.
inline Light defaultLight() {
  Light sun;
  sun.direction = glm::normalize(glm::dvec3(-1, -1, -0.5));
  sun.intensity = 3;
  return sun;
}

struct Scene {
  std::string volume;
  std::string grid;  // empty: the loader's default choice
  std::optional<Camera> camera;  // absent: framed on the volume (see frameCamera)
  std::vector<Light> lights{defaultLight()};
  double densityScale = 1;
  glm::dvec3 albedo{0.9};
  double anisotropy = 0;
  glm::dvec3 background{0};
  std::vector<Solid> solids;
  std::optional<Emission> emission;  // absent: no emission, and nothing spent on it
  Quality quality = qualityPreset("preview");
  Method method = Method::Afm;
  Output output;
};

// Whether a render of the scene reads light maps: afm, and a light that is not dark.
inline bool readsLightMaps(const Scene& scene) {
  return scene.method == Method::Afm && std::any_of(scene.lights.begin(), scene.lights.end(), [](const Light& l) { return !l.dark(); });
}

// Parses and validates; throws Error(InvalidScene) whose subject is the offending field.
Scene parseScene(const nlohmann::json& json);
Scene parseSceneText(const std::string& text);
// Reads and parses a scene file (haze-render, haze-bench); a relative `volume` is taken relative
// to the file's folder. Throws Error(NotFound) naming the file when it cannot be read.
Scene parseSceneFile(const std::filesystem::path& file);

// The default camera: looks at the centre of the world box from +Z, far enough to frame it.
Camera frameCamera(const glm::dvec3& boxMin, const glm::dvec3& boxMax, double fovYDeg = 40);

const char* methodName(Method method);

}  // namespace haze
