// Built with the tests, run by nothing: the headers the server and the tools use to reach the
// renderer must not bring GL in (issue 16). GL stays inside renderer/ (gl.h, passes.h).
#include "egl_context.h"
#include "error.h"
#include "image_metrics.h"
#include "renderer.h"
#include "scene.h"
#include "volume.h"

#if defined(GL_VERSION_1_0) || defined(__gl_h_) || defined(__gl_glcorearb_h_) || defined(__egl_h_)
#error "a public renderer header includes GL or EGL"
#endif
