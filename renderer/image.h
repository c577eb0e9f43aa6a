// Linear RGBA float images and their PNG (8-bit sRGB) and EXR (linear) files. Comparing
// images (the error figures of tests and benchmarks): image_metrics.h.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace haze {

struct Output;  // scene.h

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
// The file `output` asks for: PNG (sRGB, exposure, straight alpha when transparent) or EXR.
std::vector<unsigned char> encodeImage(const Image& image, const Output& output);

// The 8-bit sRGB code of a linear value clamped to [0, 1], as PNG output stores it.
unsigned char srgb8(float linear);

void writeFile(const std::filesystem::path& file, const std::vector<unsigned char>& bytes);

}  // namespace haze
