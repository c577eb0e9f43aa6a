// Cycles' blackbody colour, tabulated: renderer/blackbody_cycles.inc was measured from Blender
// 3.4's Principled Volume by scripts/measure-cycles-blackbody (docs/DCC.md), and is interpolated
// linearly in T.
#include "blackbody.h"

#include <algorithm>
#include <iterator>

namespace haze {
namespace {

struct Sample {
  double kelvin, r, g, b;
};

// {T (K), R, G, B}, T increasing from kBlackbodyMinKelvin to kBlackbodyMaxKelvin.
constexpr Sample kCycles[] = {
#include "blackbody_cycles.inc"
};
static_assert(std::size(kCycles) >= 2 && kCycles[0].kelvin == kBlackbodyMinKelvin &&
              kCycles[std::size(kCycles) - 1].kelvin == kBlackbodyMaxKelvin);

}  // namespace

glm::dvec3 blackbodyColor(double kelvin) {
  const double t = std::clamp(kelvin, kBlackbodyMinKelvin, kBlackbodyMaxKelvin);
  // The first sample above t (the last for t at the top), and the one before it.
  const Sample* hi = std::upper_bound(std::begin(kCycles) + 1, std::end(kCycles) - 1, t,
                                      [](double k, const Sample& s) { return k < s.kelvin; });
  const Sample* lo = hi - 1;
  return glm::mix(glm::dvec3(lo->r, lo->g, lo->b), glm::dvec3(hi->r, hi->g, hi->b),
                  (t - lo->kelvin) / (hi->kelvin - lo->kelvin));
}

glm::dvec3 blackbodyEmission(double kelvin) {
  const double t = std::max(kelvin, 0.0);
  return kBlackbodyScale * (t * t) * (t * t) * blackbodyColor(t);
}

}  // namespace haze
