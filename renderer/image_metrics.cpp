// See image_metrics.h.
#include "image_metrics.h"

#include <algorithm>
#include <cmath>

namespace haze {

double relativeRmse(const Image& actual, const Image& reference) {
  double num = 0, den = 0;
  for (std::size_t i = 0; i < actual.rgba.size(); ++i) {
    if (i % 4 == 3) continue;
    double d = double(actual.rgba[i]) - reference.rgba[i];
    num += d * d;
    den += double(reference.rgba[i]) * reference.rgba[i];
  }
  return den > 0 ? std::sqrt(num / den) : std::sqrt(num);
}

double maxAbsDifference(const Image& actual, const Image& reference) {
  double worst = 0;
  for (std::size_t i = 0; i < actual.rgba.size(); ++i)
    worst = std::max(worst, std::abs(double(actual.rgba[i]) - reference.rgba[i]));
  return worst;
}

double psnr8bit(const Image& actual, const Image& reference, double exposure) {
  const float scale = static_cast<float>(std::exp2(exposure));
  double squared = 0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < actual.rgba.size(); ++i) {
    if (i % 4 == 3) continue;
    double d = double(srgb8(actual.rgba[i] * scale)) - srgb8(reference.rgba[i] * scale);
    squared += d * d;
    ++count;
  }
  double mse = squared / double(std::max<std::size_t>(count, 1));
  return mse > 0 ? 10 * std::log10(255.0 * 255.0 / mse) : INFINITY;
}

int invalidPixels(const Image& image) {
  int bad = 0;
  for (std::size_t i = 0; i < image.rgba.size(); i += 4) {
    bool ok = image.rgba[i + 3] <= 1;
    for (int c = 0; c < 4; ++c) ok = ok && std::isfinite(image.rgba[i + c]) && image.rgba[i + c] >= 0;
    bad += ok ? 0 : 1;
  }
  return bad;
}

}  // namespace haze
