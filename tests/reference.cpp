// The tests' independent CPU rendering of SPEC §1; see reference.h.
#include "reference.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <thread>

#include "blackbody.h"

namespace haze::test {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

openvdb::Vec3d vdb(const glm::dvec3& v) { return {v.x, v.y, v.z}; }
glm::dvec3 glmOf(const openvdb::Vec3d& v) { return {v.x(), v.y(), v.z()}; }

// One grid as SPEC §1 reads it: negative, NaN and infinite values and inactive voxels count as
// the background, 0.
struct Field {
  openvdb::FloatGrid::Ptr grid;
  glm::dvec3 indexLo{0}, indexHi{-1};  // the trilinear support of the active voxels, in index space

  // The ray o + t d's parameter interval inside the support (empty when lo >= hi).
  std::pair<double, double> interval(const glm::dvec3& o, const glm::dvec3& d) const {
    const glm::dvec3 oi = glmOf(grid->transform().worldToIndex(vdb(o)));
    const glm::dvec3 di = glmOf(grid->transform().worldToIndex(vdb(o + d))) - oi;
    double lo = -kInfinity, hi = kInfinity;
    for (int a = 0; a < 3; ++a) {
      if (di[a] == 0) {
        if (oi[a] < indexLo[a] || oi[a] > indexHi[a]) return {1, 0};
        continue;
      }
      double t0 = (indexLo[a] - oi[a]) / di[a], t1 = (indexHi[a] - oi[a]) / di[a];
      lo = std::max(lo, std::min(t0, t1));
      hi = std::min(hi, std::max(t0, t1));
    }
    return {lo, hi};
  }
};

Field loadField(const openvdb::GridBase::Ptr& base, const std::filesystem::path& file) {
  Field field;
  field.grid = openvdb::gridPtrCast<openvdb::FloatGrid>(base);
  if (!field.grid) throw std::runtime_error(file.string() + ": grid '" + base->getName() + "' is not a float grid");
  for (auto value = field.grid->tree().beginValueAll(); value; ++value)
    if (!value.isValueOn() || !std::isfinite(*value) || *value < 0) value.setValue(0.0f);
  const openvdb::CoordBBox box = field.grid->evalActiveVoxelBoundingBox();
  if (!box.empty()) {
    field.indexLo = glmOf(box.min().asVec3d()) - 1.0;
    field.indexHi = glmOf(box.max().asVec3d()) + 1.0;
  }
  return field;
}

// A field's trilinear values for one thread (accessors are not shared).
struct Sampler {
  explicit Sampler(const Field& f) : field(&f), accessor(f.grid->getConstAccessor()) {}
  double at(const glm::dvec3& world) const {
    const openvdb::Vec3d index = field->grid->transform().worldToIndex(vdb(world));
    return openvdb::tools::BoxSampler::sample(accessor, index);
  }
  const Field* field;
  openvdb::FloatGrid::ConstAccessor accessor;
};

struct Hit {
  double t = kInfinity;
  glm::dvec3 normal{0}, albedo{0};
};

// The nearest solid along o + t d with t in (tMin, tMax).
std::optional<Hit> nearestSolid(const std::vector<Solid>& solids, const glm::dvec3& o, const glm::dvec3& d, double tMin,
                                double tMax) {
  Hit best;
  best.t = tMax;
  bool found = false;
  auto offer = [&](double t, const glm::dvec3& normal, const Solid& s) {
    if (t > tMin && t < best.t) best = {t, normal, s.albedo}, found = true;
  };
  for (const Solid& s : solids) {
    if (s.type == SolidType::Plane) {
      double along = glm::dot(d, s.b);
      if (along != 0) offer(glm::dot(s.a - o, s.b) / along, s.b, s);
    } else if (s.type == SolidType::Box) {
      // The faces where the ray enters and leaves, each with its outward normal.
      double enter = -kInfinity, leave = kInfinity;
      glm::dvec3 enterNormal{0}, leaveNormal{0};
      for (int a = 0; a < 3; ++a) {
        if (d[a] == 0) {
          if (o[a] < s.a[a] || o[a] > s.b[a]) enter = kInfinity;
          continue;
        }
        double t0 = (s.a[a] - o[a]) / d[a], t1 = (s.b[a] - o[a]) / d[a];
        glm::dvec3 n{0};
        n[a] = d[a] > 0 ? 1 : -1;
        if (std::min(t0, t1) > enter) enter = std::min(t0, t1), enterNormal = -n;
        if (std::max(t0, t1) < leave) leave = std::max(t0, t1), leaveNormal = n;
      }
      if (enter <= leave) {
        offer(enter, enterNormal, s);
        if (enter <= tMin) offer(leave, leaveNormal, s);
      }
    } else {
      const glm::dvec3 oc = o - s.a;
      double b = glm::dot(oc, d), disc = b * b - (glm::dot(oc, oc) - s.radius * s.radius);
      if (disc >= 0) {
        double root = std::sqrt(disc);
        for (double t : {-b - root, -b + root})
          if (t > tMin) {
            offer(t, (o + t * d - s.a) / s.radius, s);
            break;
          }
      }
    }
  }
  if (!found) return std::nullopt;
  return best;
}

double smoothstep(double e0, double e1, double x) {
  if (e0 >= e1) return x >= e0 ? 1 : 0;
  double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

double henyeyGreenstein(double cosTheta, double g) {
  double denom = 1 + g * g - 2 * g * cosTheta;
  return (1 - g * g) / (4 * kPi * denom * std::sqrt(denom));
}

// The light that reaches x before the medium and solids take their share.
struct Arrival {
  glm::dvec3 toLight{0};       // unit
  double distance = kInfinity;  // to the light
  glm::dvec3 E{0};
};

// A spot's cone at x: smoothstep(cos outer, cos inner, cos theta), a step where they are equal.
double cone(const Light& light, const glm::dvec3& x) {
  return smoothstep(std::cos(glm::radians(light.outerDeg)), std::cos(glm::radians(light.innerDeg)),
                    glm::dot(light.direction, glm::normalize(x - light.position)));
}

Arrival arrive(const Light& light, const glm::dvec3& x) {
  Arrival a;
  if (light.type == LightType::Directional) {
    a.toLight = -light.direction;
    a.E = light.color * light.intensity;
    return a;
  }
  const glm::dvec3 v = light.position - x;
  a.distance = glm::length(v);
  a.toLight = v / a.distance;
  a.E = light.color * light.intensity / (a.distance * a.distance);
  if (light.type == LightType::Spot) a.E *= cone(light, x);
  return a;
}

class Reference {
 public:
  Reference(const std::filesystem::path& file, const Scene& scene, double stepVoxels) : scene_(scene) {
    if (!scene.camera) throw std::invalid_argument("the reference needs the scene's camera");
    openvdb::initialize();
    openvdb::io::File vdbFile(file.string());
    vdbFile.open();
    // SPEC §1: the scene's grid, else "density", else the first scalar float grid.
    std::string densityName = scene.grid;
    const openvdb::GridPtrVecPtr grids = vdbFile.readAllGridMetadata();
    for (const auto& grid : *grids)
      if (densityName.empty() && grid->getName() == "density") densityName = "density";
    for (const auto& grid : *grids)
      if (densityName.empty() && grid->isType<openvdb::FloatGrid>() && grid->getGridClass() != openvdb::GRID_LEVEL_SET)
        densityName = grid->getName();
    density_ = loadField(vdbFile.readGrid(densityName), file);
    if (scene.emission) emission_ = loadField(vdbFile.readGrid(scene.emission->grid), file);
    vdbFile.close();
    double voxel = density_.grid->voxelSize()[0];
    for (const Field* f : {&density_, emission_ ? &*emission_ : nullptr})
      if (f)
        for (int a = 0; a < 3; ++a) voxel = std::min(voxel, f->grid->voxelSize()[a]);
    step_ = stepVoxels * voxel;
  }

  Image render() const {
    Image image;
    image.width = scene_.output.width;
    image.height = scene_.output.height;
    image.rgba.assign(std::size_t(image.width) * image.height * 4, 0.0f);
    const unsigned threads = std::max(1u, std::thread::hardware_concurrency());
    std::vector<std::thread> workers;
    for (unsigned w = 0; w < threads; ++w)
      workers.emplace_back([&, w] {
        Samplers samplers{Sampler(density_), emission_ ? std::optional<Sampler>(Sampler(*emission_)) : std::nullopt};
        for (int y = int(w); y < image.height; y += int(threads))
          for (int x = 0; x < image.width; ++x) {
            const glm::dvec4 pixel = shade(samplers, x, y);
            for (int c = 0; c < 4; ++c) image.rgba[(std::size_t(y) * image.width + x) * 4 + c] = float(pixel[c]);
          }
      });
    for (std::thread& worker : workers) worker.join();
    return image;
  }

 private:
  struct Samplers {
    Sampler density;
    std::optional<Sampler> emission;
  };

  // The pixel's premultiplied RGB and alpha, as the camera pass writes them.
  glm::dvec4 shade(const Samplers& samplers, int px, int py) const {
    const Camera& camera = *scene_.camera;
    const glm::dvec3 right = glm::normalize(glm::cross(camera.forward, camera.up));
    const double tanHalf = std::tan(glm::radians(camera.fovYDeg) / 2);
    const double aspect = double(scene_.output.width) / scene_.output.height;
    const double nx = 2 * (px + 0.5) / scene_.output.width - 1, ny = 1 - 2 * (py + 0.5) / scene_.output.height;
    const glm::dvec3 o = camera.position;
    const glm::dvec3 d = glm::normalize(camera.forward + tanHalf * (nx * aspect * right + ny * camera.up));

    const std::optional<Hit> hit = nearestSolid(scene_.solids, o, d, 0, kInfinity);
    const double tEnd = hit ? hit->t : kInfinity;
    auto [t0, t1] = density_.interval(o, d);
    if (emission_) {  // the medium's extent is the union of both grids' boxes
      const auto [e0, e1] = emission_->interval(o, d);
      if (e0 < e1) {
        const bool meetsDensity = t0 < t1;
        t0 = meetsDensity ? std::min(t0, e0) : e0;
        t1 = meetsDensity ? std::max(t1, e1) : e1;
      }
    }
    t0 = std::max(t0, 0.0);
    t1 = std::min(t1, tEnd);
    March march{o, d};
    if (t0 < t1) {
      const int n = int(std::ceil((t1 - t0) / step_));
      for (int i = 0; i < n; ++i) segment(samplers, march, t0 + (t1 - t0) * i / n, t0 + (t1 - t0) * (i + 1) / n, 0);
    }
    double alpha = scene_.output.transparent ? 1 - march.viewT : 1;
    if (hit) {
      march.radiance += march.viewT * surface(samplers, o + hit->t * d, *hit);
      alpha = 1;
    } else if (!scene_.output.transparent) {
      march.radiance += march.viewT * scene_.background;
    }
    return {glm::max(march.radiance, glm::dvec3(0)), alpha};
  }

  struct March {
    glm::dvec3 o, d;
    double viewT = 1;
    glm::dvec3 radiance{0};
  };

  // Adds the view segment [a, b], its medium constant at its midpoint. Near a point or spot
  // light the segment is halved until it is short against its distance r to the light: 0.05 r,
  // so the inverse square is integrated to well under 1%. Where a spot's cone is not constant
  // over it (its ends and midpoint differ), until its angle seen from the light is a
  // sixteenth of the cone's soft edge (outer - inner), and no more than 10^-4 at a hard one:
  // the midpoint rule takes a jump only to first order, and an edge narrower than the segment
  // not at all.
  void segment(const Samplers& samplers, March& march, double a, double b, int depth) const {
    if (depth < 40)
      for (const Light& light : scene_.lights) {
        if (light.type == LightType::Directional) continue;
        const auto at = [&](double t) { return march.o + t * march.d; };
        const double r = glm::length(at(std::clamp(glm::dot(light.position - march.o, march.d), a, b)) - light.position);
        double angle = 0.05;
        if (light.type == LightType::Spot) {
          const double atA = cone(light, at(a));
          if (atA != cone(light, at(b)) || atA != cone(light, at((a + b) / 2)))
            angle = std::clamp(glm::radians(light.outerDeg - light.innerDeg) / 16, 1e-4, 0.05);
        }
        if (b - a > angle * r) {
          segment(samplers, march, a, (a + b) / 2, depth + 1);
          segment(samplers, march, (a + b) / 2, b, depth + 1);
          return;
        }
      }
    const double length = b - a;
    const glm::dvec3 x = march.o + (a + b) / 2 * march.d;
    const double sigma = scene_.densityScale * samplers.density.at(x);
    glm::dvec3 source{0};
    if (sigma > 0)
      for (const Light& light : scene_.lights) {
        const Arrival arrival = arrive(light, x);
        const glm::dvec3 travel = -arrival.toLight;
        source += sigma * scene_.albedo * henyeyGreenstein(glm::dot(travel, -march.d), scene_.anisotropy) * arrival.E *
                  reaching(samplers, x, arrival);
      }
    if (samplers.emission) {
      const double e = samplers.emission->at(x);
      const Emission& em = *scene_.emission;
      source += em.mode == EmissionMode::Color ? em.color * em.intensity * e
                                               : em.intensity * blackbodyEmission(em.temperatureScale * e);
    }
    const double weight = sigma * length > 1e-9 ? -std::expm1(-sigma * length) / sigma : length;
    march.radiance += march.viewT * weight * source;
    march.viewT *= std::exp(-sigma * length);
  }

  // Tl V: the share of the light that crosses the medium and no solid on its way to x. The
  // shadow ray stops short of the light by as much as it starts off x, so a light on a solid's
  // surface lights what it faces, whichever way rounding puts that surface's hit: by 10^-7 of
  // a march step and 10^-12 of x's distance from the origin, well above double rounding and
  // below a scene's details at any scale and offset.
  double reaching(const Samplers& samplers, const glm::dvec3& x, const Arrival& arrival) const {
    const double epsilon = 1e-7 * step_ + 1e-12 * glm::length(x);
    if (nearestSolid(scene_.solids, x, arrival.toLight, epsilon, arrival.distance - epsilon)) return 0;
    auto [s0, s1] = density_.interval(x, arrival.toLight);
    s0 = std::max(s0, 0.0);
    s1 = std::min(s1, arrival.distance);
    if (s0 >= s1) return 1;
    const int n = int(std::ceil((s1 - s0) / step_));
    const double h = (s1 - s0) / n;
    double tau = 0;
    for (int i = 0; i < n && tau < 50; ++i)
      tau += h * scene_.densityScale * samplers.density.at(x + (s0 + (i + 0.5) * h) * arrival.toLight);
    return std::exp(-tau);
  }

  // albedo / pi sum max(0, n . wl) E Tl V at a solid's surface point.
  glm::dvec3 surface(const Samplers& samplers, const glm::dvec3& x, const Hit& hit) const {
    glm::dvec3 sum{0};
    for (const Light& light : scene_.lights) {
      const Arrival arrival = arrive(light, x);
      const double facing = std::max(0.0, glm::dot(hit.normal, arrival.toLight));
      if (facing > 0) sum += facing * arrival.E * reaching(samplers, x, arrival);
    }
    return hit.albedo / kPi * sum;
  }

  const Scene& scene_;
  Field density_;
  std::optional<Field> emission_;
  double step_ = 0;
};

}  // namespace

Image renderReference(const std::filesystem::path& file, const Scene& scene, double stepVoxels) {
  return Reference(file, scene, stepVoxels).render();
}

}  // namespace haze::test
