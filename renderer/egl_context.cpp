// EGL platform choice and context creation; see egl_context.h.
#include "egl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <string_view>
#include <vector>

#include "error.h"
#include "gl.h"

namespace haze {
namespace {

[[noreturn]] void fail(const std::string& why) {
  throw Error(ErrorCode::GpuUnavailable, "", "no usable EGL/OpenGL: " + why);
}

bool hasExtension(const char* list, std::string_view name) {
  if (!list) return false;
  std::string_view all(list);
  for (size_t pos = 0; (pos = all.find(name, pos)) != std::string_view::npos; pos += name.size()) {
    bool startOk = pos == 0 || all[pos - 1] == ' ';
    bool endOk = pos + name.size() == all.size() || all[pos + name.size()] == ' ';
    if (startOk && endOk) return true;
  }
  return false;
}

// The first EGL device that is not a software renderer, or EGL_NO_DEVICE_EXT.
EGLDeviceEXT findHardwareDevice() {
  const char* clientExtensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!hasExtension(clientExtensions, "EGL_EXT_device_enumeration") &&
      !hasExtension(clientExtensions, "EGL_EXT_device_base"))
    return EGL_NO_DEVICE_EXT;
  auto queryDevices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  auto queryDeviceString =
      reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(eglGetProcAddress("eglQueryDeviceStringEXT"));
  if (!queryDevices || !queryDeviceString) return EGL_NO_DEVICE_EXT;
  EGLint count = 0;
  if (!queryDevices(0, nullptr, &count) || count == 0) return EGL_NO_DEVICE_EXT;
  std::vector<EGLDeviceEXT> devices(count);
  queryDevices(count, devices.data(), &count);
  for (EGLDeviceEXT device : devices) {
    const char* extensions = queryDeviceString(device, EGL_EXTENSIONS);
    if (!hasExtension(extensions, "EGL_MESA_device_software")) return device;
  }
  return EGL_NO_DEVICE_EXT;
}

#ifndef NDEBUG
void APIENTRY logGlMessage(GLenum, GLenum type, GLuint, GLenum severity, GLsizei, const GLchar* message,
                             const void*) {
  if (severity == GL_DEBUG_SEVERITY_NOTIFICATION) return;
  std::cerr << "haze: GL " << (type == GL_DEBUG_TYPE_ERROR ? "error" : "debug") << ": " << message << "\n";
}
#endif

}  // namespace

EglContext::EglContext() {
  auto getPlatformDisplay =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (!getPlatformDisplay) fail("eglGetPlatformDisplayEXT is missing (is libEGL installed?)");

  const char* forced = std::getenv("HAZE_EGL_PLATFORM");
  std::string want = forced ? forced : "";
  if (!want.empty() && want != "device" && want != "surfaceless")
    fail("HAZE_EGL_PLATFORM must be 'device' or 'surfaceless', not '" + want + "'");

  EGLDisplay display = EGL_NO_DISPLAY;
  if (want != "surfaceless") {
    EGLDeviceEXT device = findHardwareDevice();
    if (device != EGL_NO_DEVICE_EXT) {
      display = getPlatformDisplay(EGL_PLATFORM_DEVICE_EXT, device, nullptr);
      info_.platform = "device";
    } else if (want == "device") {
      fail("HAZE_EGL_PLATFORM=device but EGL found no hardware device");
    }
  }
  if (display == EGL_NO_DISPLAY) {
    display = getPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    info_.platform = "surfaceless";
  }
  if (display == EGL_NO_DISPLAY) fail("could not open an EGL display on the " + info_.platform + " platform");
  EGLint major = 0, minor = 0;
  if (!eglInitialize(display, &major, &minor)) fail("eglInitialize failed on the " + info_.platform + " platform");
  // What is set up so far is released if a later step throws; kept once all succeed.
  auto terminate = [](void* d) { eglTerminate(static_cast<EGLDisplay>(d)); };
  std::unique_ptr<void, decltype(terminate)> displayHeld(display, terminate);

  if (!eglBindAPI(EGL_OPENGL_API)) fail("EGL cannot bind the desktop OpenGL API");
  const EGLint configAttribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_NONE};
  EGLConfig config = nullptr;
  EGLint configCount = 0;
  if (!eglChooseConfig(display, configAttribs, &config, 1, &configCount) || configCount == 0) {
    const EGLint anyAttribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    if (!eglChooseConfig(display, anyAttribs, &config, 1, &configCount) || configCount == 0)
      fail("no EGL config supports desktop OpenGL");
  }
  EGLContext context = EGL_NO_CONTEXT;
  for (int minorVersion : {5, 3}) {
    const EGLint contextAttribs[] = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, minorVersion,
                                     EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
#ifndef NDEBUG
                                     EGL_CONTEXT_OPENGL_DEBUG, EGL_TRUE,
#endif
                                     EGL_NONE};
    context = eglCreateContext(display, config, EGL_NO_CONTEXT, contextAttribs);
    if (context) break;
  }
  if (!context) fail("cannot create an OpenGL 4.3+ core context on the " + info_.platform + " platform");
  auto destroy = [display](void* c) { eglDestroyContext(display, static_cast<EGLContext>(c)); };
  std::unique_ptr<void, decltype(destroy)> contextHeld(context, destroy);
  if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context))
    fail("eglMakeCurrent without a surface failed (EGL_KHR_surfaceless_context missing?)");
  context_ = contextHeld.release();
  display_ = displayHeld.release();
  info_.vendor = reinterpret_cast<const char*>(glGetString(GL_VENDOR));
  info_.renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  info_.version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
#ifndef NDEBUG
  glEnable(GL_DEBUG_OUTPUT);
  glEnable(GL_DEBUG_OUTPUT_SYNCHRONOUS);
  glDebugMessageCallback(logGlMessage, nullptr);
#endif
}

EglContext::~EglContext() {
  auto display = static_cast<EGLDisplay>(display_);
  eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(display, static_cast<EGLContext>(context_));
  eglTerminate(display);
}

}  // namespace haze
