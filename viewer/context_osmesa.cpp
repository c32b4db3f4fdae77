// Off-screen context through OSMesa (Mesa 22 llvmpipe gives GL 4.5 core). Mesa 25.1 removed
// OSMesa; EGL surfaceless would be the second backend behind the same interface.
#include <GL/osmesa.h>

#include <vector>

#include "context.h"

namespace pmview {
namespace {

class OsMesaContext final : public GlContext {
 public:
  OsMesaContext(OSMesaContext ctx, int w, int h) : ctx_(ctx), w_(w), h_(h), pixels_(std::size_t(w) * h * 4) {}
  ~OsMesaContext() override { OSMesaDestroyContext(ctx_); }
  bool make_current() { return OSMesaMakeCurrent(ctx_, pixels_.data(), GL_UNSIGNED_BYTE, w_, h_); }
  GlLoader loader() const override {
    return [](const char* name) -> GlProc { return reinterpret_cast<GlProc>(OSMesaGetProcAddress(name)); };
  }
  int width() const override { return w_; }
  int height() const override { return h_; }

 private:
  OSMesaContext ctx_;
  int w_, h_;
  std::vector<unsigned char> pixels_;
};

}  // namespace

std::unique_ptr<GlContext> create_osmesa_context(int width, int height, std::string* error) {
  const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_STENCIL_BITS, 0,
                         OSMESA_PROFILE, OSMESA_CORE_PROFILE, OSMESA_CONTEXT_MAJOR_VERSION, 3,
                         OSMESA_CONTEXT_MINOR_VERSION, 3, 0};
  OSMesaContext ctx = OSMesaCreateContextAttribs(attribs, nullptr);
  if (!ctx) {
    if (error) *error = "OSMesaCreateContextAttribs failed (no core-profile OSMesa context)";
    return nullptr;
  }
  auto c = std::make_unique<OsMesaContext>(ctx, width, height);
  if (!c->make_current()) {
    if (error) *error = "OSMesaMakeCurrent failed";
    return nullptr;
  }
  return c;
}

}  // namespace pmview
