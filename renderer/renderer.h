// The AFM renderer: volume upload, per-light attenuation maps, the camera pass, and the
// dual-ray-marching reference. Needs a current EglContext; knows nothing of HTTP. GL-free: the
// GL objects behind GpuVolume, LightMap and Renderer are defined inside renderer/ (passes.h).
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "image.h"
#include "scene.h"
#include "volume.h"

namespace haze {

// What the camera pass's march did, summed over the image's view rays.
struct MarchCounts {
  std::uint64_t rays = 0;        // view rays (pixels)
  std::uint64_t missedBox = 0;   // rays that never entered the medium box: no march
  std::uint64_t samples = 0;     // view steps that sampled the medium (not jumped over)
  std::uint64_t emptySkips = 0;  // jumps over empty blocks of the max-density grid
  std::uint64_t earlyStops = 0;  // rays stopped once their view transmittance fell below 1e-4
  std::uint64_t surfaces = 0;    // rays that shaded a solid behind the medium
  std::uint64_t refinedRays = 0;  // rays marched again, as what the first march left out mattered (counted twice above)
};

// Milliseconds per pass that ran, in order (passes a scene did not need are absent), and what
// the camera march did.
struct PassTimes {
  std::vector<std::pair<std::string, double>> ms;
  MarchCounts march;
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

// Mirror of LightData in shaders/common.glsl (a std140 uniform block).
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

// How the DCT map (MapKind::Dct) represents each light ray's attenuation (docs/STABILITY.md
// compares them).
enum class MapBasis { OpticalDepth, Transmittance };  // the function the cosines fit
enum class MapWindow {
  None,      // the plain truncated series
  Lanczos,   // sigma factors sinc(k / K) on every texel
  Adaptive,  // per texel, the weakest Gaussian window exp(-b (k/K)^2) whose reconstruction
             // does not let transmittance rise along the ray by more than riseTolerance
};
struct MapVariant {
  MapBasis basis = MapBasis::OpticalDepth;
  bool cut = true;  // fit [Kstart, Kcut] (tau_cut = 8, continued linearly) instead of [Kstart, Kout]
  bool warp = true;  // fit in a coordinate warped at the depths where T falls to 3/4, 1/2, 1/4
  MapWindow window = MapWindow::Adaptive;
  double riseTolerance = 0.03;  // Adaptive: the largest rise of T allowed along a light ray
};

// What the renderer may leave out. Haze renders with the defaults; benchmarks and the
// stability study switch parts off to measure what they save or cost.
// How a volume's voxels lie on the GPU: one dense 3D texture, or an atlas of the occupied 8^3
// blocks' bricks with the block table as its index (docs/RENDERING.md, "Volume layout").
enum class VolumeLayout { Auto, Dense, Sparse };
// Auto takes the dense layout when the box fits the GPU's 3D textures in this many bytes.
inline constexpr std::uint64_t kDenseLayoutMaxBytes = 256ull << 20;

// What afm's camera pass does for a light lookup (RenderTuning::mapLookup): read the map, or a
// benchmark's stand-in: the light's arithmetic alone (optical depth a linear function of the
// map depth, no fetch), or that plus, from the slices map (the others take the arithmetic
// alone), one unfiltered fetch of its slices, one trilinear fetch, or its knots' fetches.
enum class MapLookup { Map, Arithmetic, NearestFetch, TrilinearFetch, KnotFetches };

struct RenderTuning {
  MapVariant map;
  VolumeLayout layout = VolumeLayout::Auto;
  bool skipEmpty = true;  // jump over empty blocks of the max-density grid
  bool earlyStop = true;  // stop a view ray once its transmittance falls below 1e-4
  bool refine = true;     // march again the pixels whose left-out light matters (camera.comp, leftOut)
  // Anything but Map: afm's camera pass takes a stand-in for every map lookup, so a benchmark
  // can tell where a lookup's time goes (MapLookup). Images are wrong then.
  MapLookup mapLookup = MapLookup::Map;
  // > 0: a view step is at most this optical depth at its block's largest extinction (the
  // steps adapt to the extinction; a benchmark compares them with more uniform steps).
  double viewStepOpticalDepth = 0;
};

// The GL textures of a GpuVolume and of a LightMap (renderer/passes.h), freed with the last
// copy that holds them, on the thread whose GL context is current.
struct VolumeTextures;
struct MapTextures;

// A volume resident on the GPU, in its local frame (world minus `originWorld`).
struct GpuVolume {
  std::shared_ptr<const VolumeTextures> textures;  // density, emission (if any), block table
  bool emits = false;                              // it holds an emission grid
  // Set when the emission grid is on its own lattice (Volume::emissionLattice), one dense
  // texture: the texture coordinate of a density voxel position is this times it.
  std::optional<glm::dmat4> emissionTexFromVoxel;
  float maxEmission = 0;                           // the emission grid's largest value
  bool sparse = false;                             // VolumeLayout::Sparse
  int level = 0;                                   // the Volume's level of detail
  glm::ivec3 dims{1};
  glm::ivec3 blocks{1};
  std::uint64_t bricks = 0;                        // sparse: atlas bricks stored
  glm::vec3 atlasTexel{0};                         // sparse: 1 / the atlas's size in texels
  bool empty = true;
  glm::dvec3 originWorld{0};
  glm::dmat4 voxelFromLocal{1};
  std::vector<glm::dvec3> cornersLocal;  // the medium box's 8 corners
  glm::dvec3 worldMin{0}, worldMax{0};    // the axis-aligned world box around them
  double diagonalWorld = 1;
  std::uint64_t bytes = 0;
};

// One light's attenuation map (and shadow map when the scene has solids). It depends on the
// volume, grid, light geometry, density scale, solids and map parameters only: lightMapKey.
struct LightMap {
  std::shared_ptr<const MapTextures> textures;  // the attenuation map, and the shadow map with solids
  LightGpu projection;   // radiance left zero: it does not change the map
  MapKind kind = MapKind::Slices;
  int coefficientCount = 0;
  MapBasis basis = MapBasis::OpticalDepth;
  std::uint64_t bytes = 0;
};

// Everything that changes light `index`'s map, as a string, prefixed by `volumeKey`, the key of
// `volume` (whose box decides whether a spot's map follows its cone). The renderer's tuning is
// left out: a server renders with the defaults only.
std::string lightMapKey(const std::string& volumeKey, const Scene& scene, int index, const GpuVolume& volume);

// How well a built map behaves, from its coefficients read back and reconstructed on the CPU
// along every texel's ray (at 65 points over [Kstart, Kcut]), as the camera pass does.
struct MapReport {
  std::uint64_t rays = 0;             // texels whose ray crosses the medium
  std::uint64_t samples = 0;          // reconstructed points
  std::uint64_t rangeViolations = 0;  // points where the raw series leaves its range (tau < 0 or
                                      // above tau(Kcut); T outside [0, 1]) before clamping
  double maxRise = 0;                 // largest rise of the clamped transmittance along a ray
  double meanRise = 0;                // per ray, averaged over rays
};
MapReport analyseLightMap(const LightMap& map);

class Renderer {
 public:
  Renderer();  // compiles the programs; a context must be current
  ~Renderer();
  RenderTuning tuning;
  GpuVolume upload(const Volume& volume) const;
  LightMap buildLightMap(const GpuVolume& volume, const Scene& scene, int index, PassTimes& times) const;
  // `maps` holds one map per scene light for Method::Afm and is ignored for Method::Dual.
  Image render(const GpuVolume& volume, const Scene& scene, const std::vector<const LightMap*>& maps,
               PassTimes& times) const;
  // Builds whatever maps the method needs, then renders. Light i's map is built on
  // mapVolumes[i] when given: another level of detail of the same volume (level_of_detail.h).
  Image renderScene(const GpuVolume& volume, const Scene& scene, PassTimes& times,
                    const std::vector<const GpuVolume*>& mapVolumes = {}) const;
  // Fits the scene's maps to one render on this GPU, whose camera pass stacks every light's map
  // layers in one texture: a slices map whose scene gave no `coefficients` takes as many slices
  // as fit (never more than it asked); otherwise throws Error(InvalidScene, "lights") for too
  // many layers, or naming quality.map_size for too many bytes, so a caller can refuse before
  // building any map.
  void fitMaps(const GpuVolume& volume, Scene& scene) const;
  // After a call that threw: drops the GL errors it left, so the next call starts clean.
  void clearErrors() const;

 private:
  // The programs are compiled on first use per set of defines: the map kind and value count
  // (compile-time constants, so their loops unroll into registers) and the volume layout.
  unsigned program(const char* file, const std::string& defines) const;
  unsigned lightProgram(const GpuVolume& volume, MapKind kind, int coefficients) const;
  // refine: the pass over the pixels whose left-out light matters (camera.comp, leftOut).
  unsigned cameraProgram(const GpuVolume& volume, const Scene& scene, bool refine) const;
  void buildLevels(const GpuVolume& volume, const Scene& scene, LightMap& map, MapTextures& textures) const;
  void buildDct(const GpuVolume& volume, const Scene& scene, LightMap& map, MapTextures& textures) const;
  void buildSlices(const GpuVolume& volume, const Scene& scene, LightMap& map, MapTextures& textures) const;

  struct Programs;  // passes.h
  std::unique_ptr<Programs> programs_;
};

}  // namespace haze
