// PNG through libpng, EXR through OpenEXR; see image.h.
#include "image.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfIO.h>
#include <ImfOutputFile.h>
#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "error.h"
#include "scene.h"

namespace haze {

unsigned char srgb8(float linear) {
  float c = std::clamp(linear, 0.0f, 1.0f);
  float s = c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
  return static_cast<unsigned char>(std::lround(s * 255.0f));
}

namespace {

// An in-memory OpenEXR output stream.
class MemoryStream : public Imf::OStream {
 public:
  MemoryStream() : Imf::OStream("memory") {}
  void write(const char c[], int n) override {
    if (position_ + n > bytes_.size()) bytes_.resize(position_ + n);
    std::memcpy(bytes_.data() + position_, c, n);
    position_ += n;
  }
  uint64_t tellp() override { return position_; }
  void seekp(uint64_t pos) override { position_ = pos; }
  std::vector<unsigned char> take() { return std::move(bytes_); }

 private:
  std::vector<unsigned char> bytes_;
  uint64_t position_ = 0;
};

}  // namespace

std::vector<unsigned char> encodePng(const Image& image, double exposure, bool transparent) {
  const float scale = static_cast<float>(std::exp2(exposure));
  std::vector<unsigned char> pixels(std::size_t(image.width) * image.height * 4);
  for (std::size_t i = 0; i < pixels.size() / 4; ++i) {
    float alpha = image.rgba[i * 4 + 3];
    float unpremultiply = transparent ? (alpha > 0 ? 1.0f / alpha : 0.0f) : 1.0f;
    for (int c = 0; c < 3; ++c) pixels[i * 4 + c] = srgb8(image.rgba[i * 4 + c] * unpremultiply * scale);
    pixels[i * 4 + 3] = transparent ? static_cast<unsigned char>(std::lround(std::clamp(alpha, 0.0f, 1.0f) * 255)) : 255;
  }
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  png.width = image.width;
  png.height = image.height;
  png.format = PNG_FORMAT_RGBA;
  png_alloc_size_t size = 0;
  if (!png_image_write_to_memory(&png, nullptr, &size, 0, pixels.data(), 0, nullptr))
    throw Error(ErrorCode::Internal, "", std::string("PNG encoding failed: ") + png.message);
  std::vector<unsigned char> bytes(size);
  if (!png_image_write_to_memory(&png, bytes.data(), &size, 0, pixels.data(), 0, nullptr))
    throw Error(ErrorCode::Internal, "", std::string("PNG encoding failed: ") + png.message);
  bytes.resize(size);
  return bytes;
}

std::vector<unsigned char> encodeExr(const Image& image, bool half) {
  Imf::Header header(image.width, image.height);
  Imf::PixelType type = half ? Imf::HALF : Imf::FLOAT;
  const char* names[4] = {"R", "G", "B", "A"};
  for (const char* name : names) header.channels().insert(name, Imf::Channel(type));
  std::vector<Imath::half> halves;
  if (half) halves.assign(image.rgba.begin(), image.rgba.end());
  Imf::FrameBuffer frame;
  const std::size_t pixelStride = 4 * (half ? sizeof(Imath::half) : sizeof(float));
  char* base = half ? reinterpret_cast<char*>(halves.data()) : reinterpret_cast<char*>(const_cast<float*>(image.rgba.data()));
  for (int c = 0; c < 4; ++c)
    frame.insert(names[c], Imf::Slice(type, base + c * (half ? sizeof(Imath::half) : sizeof(float)), pixelStride,
                                      pixelStride * image.width));
  MemoryStream stream;
  {
    // The file's line offset table is written when it closes: take the bytes after that.
    Imf::OutputFile file(stream, header);
    file.setFrameBuffer(frame);
    file.writePixels(image.height);
  }
  return stream.take();
}

Image decodeExr(const std::filesystem::path& path) {
  Imf::InputFile file(path.c_str());
  Imath::Box2i window = file.header().dataWindow();
  Image image;
  image.width = window.max.x - window.min.x + 1;
  image.height = window.max.y - window.min.y + 1;
  image.rgba.assign(std::size_t(image.width) * image.height * 4, 0.0f);
  Imf::FrameBuffer frame;
  const char* names[4] = {"R", "G", "B", "A"};
  char* base = reinterpret_cast<char*>(image.rgba.data()) -
               (std::size_t(window.min.y) * image.width + window.min.x) * 4 * sizeof(float);
  for (int c = 0; c < 4; ++c)
    frame.insert(names[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), 4 * sizeof(float),
                                      4 * sizeof(float) * image.width));
  file.setFrameBuffer(frame);
  file.readPixels(window.min.y, window.max.y);
  return image;
}

std::vector<unsigned char> encodeImage(const Image& image, const Output& output) {
  return output.format == "png" ? encodePng(image, output.exposure, output.transparent) : encodeExr(image, output.half);
}

void writeFile(const std::filesystem::path& file, const std::vector<unsigned char>& bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  if (!out) throw Error(ErrorCode::NotFound, file.string(), "cannot write the file");
}

}  // namespace haze
