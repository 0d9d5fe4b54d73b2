#pragma once
/// \file offscreen_gl.hpp
/// Offscreen OpenGL for VTK without an X server (internal to reports/; includes VTK).
///
/// Debian's VTK 9.1 is built for X only: creating a normal render window without DISPLAY
/// aborts the process. So the report renders through an OSMesa core-profile 3.2 context
/// (Mesa llvmpipe, no X at all) and a vtkGenericOpenGLRenderWindow that draws into the current
/// context. Debian's GLEW looks GL entry points up through GLX; offscreen_gl.cpp therefore
/// defines glXGetProcAddressARB (forwarding to OSMesaGetProcAddress) and the three other GLX
/// calls GLEW makes, and the executable exports them (reports/CMakeLists.txt: a dynamic list).
/// One context per process, used from one thread (the caller's); it is never destroyed.
#include <string>

#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkSmartPointer.h>

namespace lamiflow::reports::gl {

/// A render window of width x height pixels drawing into the process's OSMesa context
/// (created on the first call). Returns nullptr and sets *why when OSMesa cannot give a
/// core-profile context or GLEW cannot be initialized through it.
vtkSmartPointer<vtkGenericOpenGLRenderWindow> offscreen_window(int width, int height, std::string* why);

}  // namespace lamiflow::reports::gl
