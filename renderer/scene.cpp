// Strict scene JSON reader: every key is known, every value typed and in range; see scene.h.
#include "scene.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "error.h"

namespace haze {
namespace {

using nlohmann::json;

[[noreturn]] void bad(const std::string& field, const std::string& message) {
  throw Error(ErrorCode::InvalidScene, field, message);
}

// Reads one JSON object; keys not read by the time `finish` runs are reported by name.
class ObjectReader {
 public:
  ObjectReader(const json& value, std::string path) : value_(value), path_(std::move(path)) {
    if (!value_.is_object()) bad(path_.empty() ? "scene" : path_, "must be an object");
  }

  bool has(const std::string& key) const { return value_.contains(key); }
  std::string field(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  const json& get(const std::string& key) {
    read_.insert(key);
    return value_.at(key);
  }

  double number(const std::string& key, double fallback, double lo, double hi, bool openLo = false,
                bool openHi = false) {
    if (!has(key)) return fallback;
    return checkNumber(get(key), field(key), lo, hi, openLo, openHi);
  }
  int integer(const std::string& key, int fallback, int lo, int hi) {
    if (!has(key)) return fallback;
    const json& v = get(key);
    if (!v.is_number_integer()) bad(field(key), "must be an integer");
    long long n = v.get<long long>();
    if (n < lo || n > hi) bad(field(key), "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return static_cast<int>(n);
  }
  bool boolean(const std::string& key, bool fallback) {
    if (!has(key)) return fallback;
    const json& v = get(key);
    if (!v.is_boolean()) bad(field(key), "must be true or false");
    return v.get<bool>();
  }
  std::string string(const std::string& key, const std::string& fallback) {
    if (!has(key)) return fallback;
    const json& v = get(key);
    if (!v.is_string()) bad(field(key), "must be a string");
    return v.get<std::string>();
  }
  std::string choice(const std::string& key, const std::string& fallback, const std::vector<std::string>& allowed) {
    std::string s = string(key, fallback);
    for (const auto& a : allowed)
      if (s == a) return s;
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    bad(field(key), "must be one of " + list + " (got '" + s + "')");
  }
  glm::dvec3 vec3(const std::string& key, glm::dvec3 fallback, double lo = -Limits::kMaxCoordinate,
                  double hi = Limits::kMaxCoordinate) {
    if (!has(key)) return fallback;
    return checkVec3(get(key), field(key), lo, hi);
  }
  glm::dvec3 direction(const std::string& key, glm::dvec3 fallback) {
    glm::dvec3 v = vec3(key, fallback);
    double length = glm::length(v);
    if (!(length > 1e-12)) bad(field(key), "must not be a zero vector");
    return v / length;
  }
  std::string require(const std::string& key) {
    if (!has(key)) bad(field(key), "is required");
    return field(key);
  }

  void finish() const {
    for (auto it = value_.begin(); it != value_.end(); ++it)
      if (!read_.count(it.key())) bad(field(it.key()), "unknown field");
  }

  static double checkNumber(const json& v, const std::string& field, double lo, double hi, bool openLo, bool openHi) {
    if (!v.is_number()) bad(field, "must be a number");
    double x = v.get<double>();
    if (!std::isfinite(x)) bad(field, "must be finite");
    bool below = openLo ? x <= lo : x < lo;
    bool above = openHi ? x >= hi : x > hi;
    if (below || above) {
      auto fmt = [](double d) {
        std::string s = std::to_string(d);
        s.erase(s.find_last_not_of('0') + 1);
        if (!s.empty() && s.back() == '.') s.pop_back();
        return s;
      };
      std::string range = std::string(openLo ? "(" : "[") + (std::isinf(lo) ? "-inf" : fmt(lo)) + ", " +
                          (std::isinf(hi) ? "inf" : fmt(hi)) + (openHi ? ")" : "]");
      bad(field, "must be in " + range);
    }
    return x;
  }
  static glm::dvec3 checkVec3(const json& v, const std::string& field, double lo, double hi) {
    if (!v.is_array() || v.size() != 3) bad(field, "must be an array of 3 numbers");
    glm::dvec3 out;
    for (int i = 0; i < 3; ++i) out[i] = checkNumber(v[i], field + "[" + std::to_string(i) + "]", lo, hi, false, false);
    return out;
  }

 private:
  const json& value_;
  std::string path_;
  std::set<std::string> read_;
};

Camera readCamera(const json& value) {
  ObjectReader r(value, "camera");
  Camera camera;
  camera.fovYDeg = r.number("fov_y_deg", 40, 0, 180, true, true);
  if (r.has("matrix")) {
    for (const char* key : {"position", "look_at", "up"})
      if (r.has(key)) bad(r.field(key), "cannot be combined with camera.matrix");
    const json& m = r.get("matrix");
    if (!m.is_array() || m.size() != 16) bad("camera.matrix", "must be an array of 16 numbers (column-major)");
    glm::dmat4 worldFromCamera;
    for (int i = 0; i < 16; ++i)
      worldFromCamera[i / 4][i % 4] = ObjectReader::checkNumber(m[i], "camera.matrix[" + std::to_string(i) + "]",
                                                              -Limits::kMaxCoordinate, Limits::kMaxCoordinate, false, false);
    glm::dvec3 back(worldFromCamera[2]), up(worldFromCamera[1]);
    if (glm::length(back) < 1e-12 || glm::length(glm::cross(up, back)) < 1e-12 * glm::length(up) * glm::length(back))
      bad("camera.matrix", "its rotation part is singular");
    camera.forward = -glm::normalize(back);
    camera.up = glm::normalize(up - glm::dot(up, camera.forward) * camera.forward);
    camera.position = glm::dvec3(worldFromCamera[3]);
  } else {
    camera.position = r.vec3("position", {0, 0, 3});
    glm::dvec3 lookAt = r.vec3("look_at", {0, 0, 0});
    glm::dvec3 toTarget = lookAt - camera.position;
    if (!(glm::length(toTarget) > 1e-12 * std::max(1.0, glm::length(camera.position))))
      bad("camera.look_at", "must differ from camera.position");
    camera.forward = glm::normalize(toTarget);
    glm::dvec3 up = r.direction("up", {0, 1, 0});
    glm::dvec3 orthogonal = up - glm::dot(up, camera.forward) * camera.forward;
    if (glm::length(orthogonal) < 1e-9) bad("camera.up", "must not be parallel to the view direction");
    camera.up = glm::normalize(orthogonal);
  }
  r.finish();
  return camera;
}

Light readLight(const json& value, const std::string& path) {
  ObjectReader r(value, path);
  Light light;
  std::string type = r.choice("type", "directional", {"directional", "point", "spot"});
  light.type = type == "directional" ? LightType::Directional : type == "point" ? LightType::Point : LightType::Spot;
  light.color = r.vec3("color", {1, 1, 1}, 0, INFINITY);
  light.intensity = r.number("intensity", 1, 0, INFINITY);
  if (light.type == LightType::Directional) {
    light.direction = r.direction("direction", {0, -1, 0});
  } else {
    r.require("position");
    light.position = r.vec3("position", {0, 0, 0});
  }
  if (light.type == LightType::Spot) {
    light.direction = r.direction("direction", {0, -1, 0});
    light.outerDeg = r.number("outer_deg", 30, 0, 90, true, false);
    light.innerDeg = r.number("inner_deg", std::min(20.0, light.outerDeg), 0, light.outerDeg);
  }
  r.finish();
  return light;
}

Solid readSolid(const json& value, const std::string& path) {
  ObjectReader r(value, path);
  Solid solid;
  r.require("type");
  std::string type = r.choice("type", "plane", {"plane", "box", "sphere"});
  solid.albedo = r.vec3("albedo", {0.5, 0.5, 0.5}, 0, 1);
  if (type == "plane") {
    solid.type = SolidType::Plane;
    solid.a = r.vec3("point", {0, 0, 0});
    solid.b = r.direction("normal", {0, 1, 0});
  } else if (type == "box") {
    solid.type = SolidType::Box;
    r.require("min");
    r.require("max");
    solid.a = r.vec3("min", {0, 0, 0});
    solid.b = r.vec3("max", {0, 0, 0});
    for (int i = 0; i < 3; ++i)
      if (!(solid.b[i] > solid.a[i])) bad(path + ".max", "must be greater than min in every axis");
  } else {
    solid.type = SolidType::Sphere;
    r.require("center");
    solid.a = r.vec3("center", {0, 0, 0});
    solid.radius = r.number("radius", 1, 0, INFINITY, true, false);
  }
  r.finish();
  return solid;
}

// The map faces of `lights` at the most: one a sun, six a point or spot light (a cube).
std::uint64_t mapFaces(const std::vector<Light>& lights) {
  std::uint64_t faces = 0;
  for (const Light& light : lights) faces += light.type == LightType::Directional ? 1 : 6;
  return faces;
}

// The slices a slices map of a scene that gives no `coefficients` stores: at least one for
// every `stepsPerSlice` light steps, so that more light steps converge along the ray too, at
// most kMaxSlices, never below `least`. The renderer lowers it where the scene's maps would not
// fit one render's slice layers (Renderer::fitMaps).
int slicesForSteps(const Quality& q, int least, int stepsPerSlice) {
  if (q.map != MapKind::Slices) return q.coefficients;
  int most = Limits::kMaxSlices;
  while (!validSliceCount(most)) most -= 4;
  int wanted = (q.lightSteps / stepsPerSlice + 3) / 4 * 4;
  while (!validSliceCount(wanted)) wanted += 4;
  return std::max(least, std::min(wanted, most));
}

// A map size for a scene that gives none: its texels no coarser than the view ray's spacing of
// lookups (a sun's map spans the box's projection, at most its diagonal, in mapSize texels; a
// lookup comes every samplesPerLookup view steps of the diagonal over viewSteps), so that more
// view steps converge to the model, the map's blend of neighbouring texels included. Never
// below the preset's size, and within a quarter of Limits::kMaxMapBytes for the scene's
// lights, counting each point or spot light as a cube.
int mapSizeForSteps(const Quality& q, const std::vector<Light>& lights) {
  const double texelBytes = double(std::max<std::uint64_t>(mapFaces(lights), 1)) * double(mapTexelBytes(q.map, q.coefficients) + 4);
  const int fits = int(std::sqrt(double(Limits::kMaxMapBytes / 4) / texelBytes));
  return std::max(q.mapSize, std::min({lookupsPerDiagonal(q), fits, Limits::kMaxMapSize}));
}

Quality readQuality(const json& value, const std::vector<Light>& lights) {
  if (value.is_string()) return qualityPreset(value.get<std::string>());
  ObjectReader r(value, "quality");
  Quality q = qualityPreset(r.string("preset", "preview"), "quality.preset");
  q.mapSize = r.integer("map_size", q.mapSize, Limits::kMinMapSize, Limits::kMaxMapSize);
  q.coefficients = r.integer("coefficients", q.coefficients, Limits::kMinCoefficients, Limits::kMaxSlices);
  if (q.coefficients % 4 != 0) bad("quality.coefficients", "must be a multiple of 4");
  q.lightSteps = r.integer("light_steps", q.lightSteps, 1, Limits::kMaxSteps);
  q.viewSteps = r.integer("view_steps", q.viewSteps, 1, Limits::kMaxSteps);
  q.samplesPerLookup = r.integer("samples_per_lookup", q.samplesPerLookup, 1, Limits::kMaxSamplesPerLookup);
  std::vector<std::string> mapNames;
  for (MapKind kind : kMapKinds) mapNames.push_back(mapKindName(kind));
  q.map = *mapKindFromName(r.choice("map", mapKindName(q.map), mapNames));
  if (q.map != MapKind::Slices && q.coefficients > Limits::kMaxCoefficients)
    bad("quality.coefficients", "must be at most " + std::to_string(Limits::kMaxCoefficients) + " with the " +
                                    mapKindName(q.map) + " map (" + std::to_string(Limits::kMaxSlices) + " with slices)");
  if (r.has("lod") && r.get("lod").is_string()) {
    if (r.get("lod") != "auto") bad("quality.lod", "must be \"auto\" or an integer in [0, " + std::to_string(Quality::kMaxLevel) + "]");
  } else {
    q.lod = r.integer("lod", q.lod, 0, Quality::kMaxLevel);
  }
  q.coefficientsGiven = r.has("coefficients");
  q.mapSizeGiven = r.has("map_size");
  if (!q.coefficientsGiven) q.coefficients = slicesForSteps(q, q.coefficients, 8);
  if (!q.mapSizeGiven) q.mapSize = mapSizeForSteps(q, lights);
  r.finish();
  return q;
}

Emission readEmission(const json& value) {
  ObjectReader r(value, "emission");
  Emission e;
  r.require("grid");
  e.grid = r.string("grid", "");
  if (e.grid.empty()) bad("emission.grid", "must not be empty");
  e.mode = r.choice("mode", "color", {"color", "blackbody"}) == "blackbody" ? EmissionMode::Blackbody : EmissionMode::Color;
  e.color = r.vec3("color", {1, 1, 1}, 0, 1e12);
  e.intensity = r.number("intensity", 1, 0, 1e12);
  e.temperatureScale = r.number("temperature_scale", 1, 0, 1e6);
  r.finish();
  return e;
}

Output readOutput(const json& value) {
  ObjectReader r(value, "output");
  Output out;
  out.width = r.integer("width", out.width, 1, Limits::kMaxImageSide);
  out.height = r.integer("height", out.height, 1, Limits::kMaxImageSide);
  if (long(out.width) * out.height > Limits::kMaxPixels)
    bad("output.width", "width x height must be at most " + std::to_string(Limits::kMaxPixels) + " pixels");
  out.format = r.choice("format", "png", {"png", "exr"});
  out.exposure = r.number("exposure", 0, -64, 64);
  out.transparent = r.boolean("transparent", false);
  out.half = r.boolean("half", false);
  r.finish();
  return out;
}

}  // namespace

int lookupsPerDiagonal(const Quality& q) { return (q.viewSteps + q.samplesPerLookup - 1) / q.samplesPerLookup; }

int insideSliceCount(const Quality& q) { return slicesForSteps(q, std::max(q.coefficients, q.slicesInside), 4); }

int cubeFaceSize(const Quality& q) {
  if (q.mapSizeGiven || q.cubeMapSize <= 0) return q.mapSize;
  return std::min(q.mapSize, std::max(q.cubeMapSize, lookupsPerDiagonal(q)));
}

// Chosen from the error-versus-time study (docs/ERROR_VS_TIME.md): the view steps dominate
// the error, maps beyond 256 texels and light steps beyond 128 barely matter at preview.
Quality qualityPreset(const std::string& name, const std::string& field) {
  if (name == "draft") return {"draft", 128, 24, 64, 64, MapKind::Slices, Quality::kAutoLevel, 2, 1, 64, 48};
  if (name == "preview") return {"preview", 512, 56, 128, 192, MapKind::Slices, Quality::kAutoLevel, 4, 1, 256, 112};
  if (name == "final") return {"final", 512, 100, 256, 384, MapKind::Slices, Quality::kAutoLevel, 8, 1, 512, 200};
  bad(field, "must be one of draft, preview, final (got '" + name + "')");
}

std::optional<MapKind> mapKindFromName(const std::string& name) {
  for (MapKind kind : kMapKinds)
    if (name == mapKindName(kind)) return kind;
  return std::nullopt;
}

std::uint64_t mapTexelBytes(MapKind kind, int coefficients) {
  const std::uint64_t c = std::uint64_t(coefficients);
  if (kind == MapKind::Slices) return 2 * c + 16 * kKnotLayers;  // R16 slices, RGBA32F knots
  if (kind == MapKind::Levels) return 2 * c;                     // RGBA16 channels
  return 16 * (2 + c / 4);                                       // RGBA32F range, warp, series
}

const char* mapKindName(MapKind kind) {
  return kind == MapKind::Dct ? "dct" : kind == MapKind::Slices ? "slices" : "levels";
}

Scene parseScene(const json& value) {
  ObjectReader r(value, "");
  Scene scene;
  r.require("volume");
  scene.volume = r.string("volume", "");
  if (scene.volume.empty()) bad("volume", "must not be empty");
  scene.grid = r.string("grid", "");
  if (r.has("camera")) scene.camera = readCamera(r.get("camera"));
  if (r.has("lights")) {
    const json& lights = r.get("lights");
    if (!lights.is_array()) bad("lights", "must be an array");
    if (lights.size() > Limits::kMaxLights) bad("lights", "at most " + std::to_string(Limits::kMaxLights) + " lights");
    scene.lights.clear();
    for (size_t i = 0; i < lights.size(); ++i) scene.lights.push_back(readLight(lights[i], "lights[" + std::to_string(i) + "]"));
  }
  if (r.has("medium")) {
    ObjectReader m(r.get("medium"), "medium");
    scene.densityScale = m.number("density_scale", 1, 0, 1e12);
    scene.albedo = m.vec3("albedo", scene.albedo, 0, 1);
    scene.anisotropy = m.number("anisotropy", 0, -1, 1, true, true);
    m.finish();
  }
  scene.background = r.vec3("background", {0, 0, 0}, 0, INFINITY);
  if (r.has("solids")) {
    const json& solids = r.get("solids");
    if (!solids.is_array()) bad("solids", "must be an array");
    if (solids.size() > Limits::kMaxSolids) bad("solids", "at most " + std::to_string(Limits::kMaxSolids) + " solids");
    for (size_t i = 0; i < solids.size(); ++i) scene.solids.push_back(readSolid(solids[i], "solids[" + std::to_string(i) + "]"));
  }
  if (r.has("emission")) scene.emission = readEmission(r.get("emission"));
  if (r.has("quality")) scene.quality = readQuality(r.get("quality"), scene.lights);
  scene.method = r.choice("method", "afm", {"afm", "dual"}) == "dual" ? Method::Dual : Method::Afm;
  if (r.has("output")) scene.output = readOutput(r.get("output"));
  r.finish();
  return scene;
}

Scene parseSceneText(const std::string& text) {
  json value;
  try {
    value = json::parse(text);
  } catch (const json::exception& e) {
    bad("scene", std::string("is not valid JSON (") + e.what() + ")");
  }
  return parseScene(value);
}

Scene parseSceneFile(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw Error(ErrorCode::NotFound, file.string(), "cannot open the scene file");
  std::stringstream text;
  text << in.rdbuf();
  Scene scene = parseSceneText(text.str());
  if (std::filesystem::path(scene.volume).is_relative()) scene.volume = (file.parent_path() / scene.volume).string();
  return scene;
}

Camera frameCamera(const glm::dvec3& boxMin, const glm::dvec3& boxMax, double fovYDeg) {
  glm::dvec3 centre = 0.5 * (boxMin + boxMax);
  double radius = 0.5 * glm::length(boxMax - boxMin);
  double distance = radius / std::sin(glm::radians(fovYDeg) * 0.5);
  Camera camera;
  camera.fovYDeg = fovYDeg;
  camera.position = centre + glm::dvec3(0, 0, std::max(distance, 1e-30));
  camera.forward = {0, 0, -1};
  camera.up = {0, 1, 0};
  return camera;
}

const char* methodName(Method method) { return method == Method::Afm ? "afm" : "dual"; }

}  // namespace haze
