// Owns a headless EGL display and an OpenGL 4.5 (at least 4.3) core context, current on the
// constructing thread. Picks EGL's device platform when a real GPU is present, else Mesa's
// surfaceless platform; HAZE_EGL_PLATFORM=device|surfaceless forces one.
#pragma once

#include <string>

namespace haze {

struct GpuInfo {
  std::string platform;  // "device" or "surfaceless"
  std::string vendor;
  std::string renderer;
  std::string version;
};

class EglContext {
 public:
  EglContext();  // throws Error(GpuUnavailable) with the reason
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  const GpuInfo& info() const { return info_; }

 private:
  void* display_ = nullptr;
  void* context_ = nullptr;
  GpuInfo info_;
};

}  // namespace haze
