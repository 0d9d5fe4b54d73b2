#include "reports/offscreen_gl.hpp"

#include <cstring>
#include <vector>

#define GLAPI extern
#include <GL/osmesa.h>

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>

// GLX entry points for Debian's GLEW (see offscreen_gl.hpp). GLEW's glxewInit needs a
// non-null "display" and GLX >= 1.2; nothing else in the process uses GLX.
extern "C" {
using LamiflowGlProc = void (*)();
static char lamiflow_dummy_display[64];
__attribute__((visibility("default"))) void* glXGetCurrentDisplay() { return lamiflow_dummy_display; }
__attribute__((visibility("default"))) int glXQueryVersion(void*, int* major, int* minor) {
  if (major) *major = 1;
  if (minor) *minor = 4;
  return 1;
}
__attribute__((visibility("default"))) const char* glXGetClientString(void*, int) { return ""; }
__attribute__((visibility("default"))) LamiflowGlProc glXGetProcAddressARB(const unsigned char* name) {
  const char* n = reinterpret_cast<const char*>(name);
  if (std::strcmp(n, "glXGetCurrentDisplay") == 0) return reinterpret_cast<LamiflowGlProc>(&glXGetCurrentDisplay);
  if (std::strcmp(n, "glXQueryVersion") == 0) return reinterpret_cast<LamiflowGlProc>(&glXQueryVersion);
  if (std::strcmp(n, "glXGetClientString") == 0) return reinterpret_cast<LamiflowGlProc>(&glXGetClientString);
  if (n[0] == 'g' && n[1] == 'l' && n[2] == 'X') return nullptr;
  return reinterpret_cast<LamiflowGlProc>(OSMesaGetProcAddress(n));
}
__attribute__((visibility("default"))) LamiflowGlProc glXGetProcAddress(const unsigned char* name) {
  return glXGetProcAddressARB(name);
}
}

namespace lamiflow::reports::gl {
namespace {

struct Context {
  OSMesaContext ctx = nullptr;
  std::vector<unsigned char> buffer;
  int width = 0, height = 0;
  bool failed = false;
  std::string why;
};

Context& context() {
  static Context c;
  return c;
}

bool make_current(int w, int h, std::string* why) {
  Context& c = context();
  if (c.failed) {
    if (why) *why = c.why;
    return false;
  }
  if (!c.ctx) {
    const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_STENCIL_BITS, 8,
                           OSMESA_PROFILE, OSMESA_CORE_PROFILE, OSMESA_CONTEXT_MAJOR_VERSION, 3,
                           OSMESA_CONTEXT_MINOR_VERSION, 2, 0};
    c.ctx = OSMesaCreateContextAttribs(attribs, nullptr);
    if (!c.ctx) {
      c.failed = true;
      c.why = "OSMesa could not create an OpenGL 3.2 core-profile context";
      if (why) *why = c.why;
      return false;
    }
  }
  if (w != c.width || h != c.height) {
    c.buffer.assign(static_cast<std::size_t>(w) * h * 4, 0);
    c.width = w;
    c.height = h;
  }
  if (!OSMesaMakeCurrent(c.ctx, c.buffer.data(), GL_UNSIGNED_BYTE, w, h)) {
    if (why) *why = "OSMesaMakeCurrent failed";
    return false;
  }
  return true;
}

void on_is_current(vtkObject*, unsigned long, void*, void* call_data) {
  if (call_data) *static_cast<bool*>(call_data) = OSMesaGetCurrentContext() == context().ctx;
}
void on_make_current(vtkObject*, unsigned long, void*, void*) {
  Context& c = context();
  if (c.ctx && OSMesaGetCurrentContext() != c.ctx) OSMesaMakeCurrent(c.ctx, c.buffer.data(), GL_UNSIGNED_BYTE, c.width, c.height);
}

}  // namespace

vtkSmartPointer<vtkGenericOpenGLRenderWindow> offscreen_window(int width, int height, std::string* why) {
  if (!make_current(width, height, why)) return nullptr;
  auto win = vtkSmartPointer<vtkGenericOpenGLRenderWindow>::New();
  win->SetSize(width, height);
  win->SetOffScreenRendering(1);
  win->SetMultiSamples(0);
  auto is_current = vtkSmartPointer<vtkCallbackCommand>::New();
  is_current->SetCallback(on_is_current);
  win->AddObserver(vtkCommand::WindowIsCurrentEvent, is_current);
  auto make = vtkSmartPointer<vtkCallbackCommand>::New();
  make->SetCallback(on_make_current);
  win->AddObserver(vtkCommand::WindowMakeCurrentEvent, make);
  win->SetReadyForRendering(true);
  win->SetIsCurrent(true);
  if (!win->InitializeFromCurrentContext()) {
    if (why) *why = "VTK could not initialize OpenGL from the OSMesa context (GLEW)";
    return nullptr;
  }
  return win;
}

}  // namespace lamiflow::reports::gl
