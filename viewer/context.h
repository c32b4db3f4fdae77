// The GL context behind the renderer: a GLFW window or an OSMesa off-screen buffer. The renderer
// only needs the context current and its getProcAddress (for glad).
#pragma once
#include <memory>
#include <string>

namespace pmview {

using GlProc = void (*)();
using GlLoader = GlProc (*)(const char* name);

class GlContext {
 public:
  virtual ~GlContext() = default;
  virtual GlLoader loader() const = 0;  // resolves GL entry points for this context
  virtual int width() const = 0;        // framebuffer size, pixels
  virtual int height() const = 0;
  virtual void present() {}            // swap buffers (nothing off-screen)
};

// An OSMesa core-profile context (GL 3.3 or newer) rendering into a w x h RGBA buffer; made
// current. nullptr with *error set when OSMesa cannot give one.
std::unique_ptr<GlContext> create_osmesa_context(int width, int height, std::string* error);

}  // namespace pmview
