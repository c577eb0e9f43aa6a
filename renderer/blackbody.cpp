// Planck's law integrated against the CIE 1931 colour matching functions (the multi-lobe
// Gaussian fit of Wyman, Sloan and Shirley, JCGT 2013), then XYZ to linear Rec.709.
#include "blackbody.h"

#include <algorithm>
#include <cmath>

namespace haze {
namespace {

// One lobe of the fit: a Gaussian with separate widths below and above its centre.
double lobe(double lambda, double centre, double below, double above) {
  double t = (lambda - centre) / (lambda < centre ? below : above);
  return std::exp(-0.5 * t * t);
}

glm::dvec3 cieXyz(double lambdaNm) {
  double x = 1.056 * lobe(lambdaNm, 599.8, 37.9, 31.0) + 0.362 * lobe(lambdaNm, 442.0, 16.0, 26.7) -
             0.065 * lobe(lambdaNm, 501.1, 20.4, 26.2);
  double y = 0.821 * lobe(lambdaNm, 568.8, 46.9, 40.5) + 0.286 * lobe(lambdaNm, 530.9, 16.3, 31.1);
  double z = 1.217 * lobe(lambdaNm, 437.0, 11.8, 36.0) + 0.681 * lobe(lambdaNm, 459.0, 26.0, 13.8);
  return {x, y, z};
}

}  // namespace

glm::dvec3 blackbodyColor(double kelvin) {
  const double t = std::clamp(kelvin, kBlackbodyMinKelvin, kBlackbodyMaxKelvin);
  constexpr double kC2 = 1.4387769e7;  // second radiation constant, nm K
  glm::dvec3 xyz(0);
  for (double lambda = 360; lambda <= 830; lambda += 1) {
    double planck = 1 / (std::pow(lambda, 5) * std::expm1(kC2 / (lambda * t)));
    xyz += planck * cieXyz(lambda);
  }
  xyz /= xyz.y;  // luminance 1
  glm::dvec3 rgb(3.2404542 * xyz.x - 1.5371385 * xyz.y - 0.4985314 * xyz.z,
                 -0.9692660 * xyz.x + 1.8760108 * xyz.y + 0.0415560 * xyz.z,
                 0.0556434 * xyz.x - 0.2040259 * xyz.y + 1.0572252 * xyz.z);
  return glm::max(rgb, glm::dvec3(0));
}

glm::dvec3 blackbodyEmission(double kelvin) {
  const double t = std::max(kelvin, 0.0);
  return kBlackbodyScale * (t * t) * (t * t) * blackbodyColor(t);
}

}  // namespace haze
