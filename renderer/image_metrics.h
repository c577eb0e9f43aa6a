// Comparing images: the error figures of the tests, the benchmarks and haze-render --compare-dual.
#pragma once

#include "image.h"

namespace haze {

// sqrt(sum of squared RGB differences / sum of squared reference RGB): the error figure of the
// tests and benchmarks.
double relativeRmse(const Image& actual, const Image& reference);
double maxAbsDifference(const Image& actual, const Image& reference);  // over RGBA
// PSNR in dB of the 8-bit sRGB images (RGB, exposure applied) that PNG output would hold;
// infinite when they are identical.
double psnr8bit(const Image& actual, const Image& reference, double exposure);
// Pixels that break the renderer's contract: a channel not finite or negative, or alpha above 1.
int invalidPixels(const Image& image);

}  // namespace haze
