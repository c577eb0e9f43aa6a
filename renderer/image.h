// Linear RGBA float images and their PNG (8-bit sRGB) and EXR (linear) files.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace haze {

struct Image {
  int width = 0, height = 0;
  std::vector<float> rgba;  // row 0 at the top; RGB premultiplied by A as the camera pass wrote it

  float at(int x, int y, int channel) const { return rgba[(std::size_t(y) * width + x) * 4 + channel]; }
};

// PNG: sRGB of RGB * 2^exposure clamped to [0, 1]; straight alpha when `transparent`.
std::vector<unsigned char> encodePng(const Image& image, double exposure, bool transparent);
// EXR: linear premultiplied RGBA, 32-bit or half floats.
std::vector<unsigned char> encodeExr(const Image& image, bool half);
Image decodeExr(const std::filesystem::path& file);

// sqrt(sum of squared RGB differences / sum of squared reference RGB): the error figure of the
// tests and benchmarks.
double relativeRmse(const Image& actual, const Image& reference);
double maxAbsDifference(const Image& actual, const Image& reference);  // over RGBA
// PSNR in dB of the 8-bit sRGB images (RGB, exposure applied) that PNG output would hold;
// infinite when they are identical.
double psnr8bit(const Image& actual, const Image& reference, double exposure);
// Pixels that break the renderer's contract: a channel not finite or negative, or alpha above 1.
int invalidPixels(const Image& image);

void writeFile(const std::filesystem::path& file, const std::vector<unsigned char>& bytes);

}  // namespace haze
