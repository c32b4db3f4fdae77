#include "pm/cameras.h"

#include "source_document.h"

namespace pm {

std::vector<SceneCamera> scene_cameras(const Scene& scene) {
  std::vector<SceneCamera> out;
  if (!scene.source) return out;
  const tinygltf::Model& m = scene.source->model;
  for (std::size_t n = 0; n < m.nodes.size() && n < scene.nodes.size(); ++n) {
    const int c = m.nodes[n].camera;
    if (c < 0 || c >= int(m.cameras.size())) continue;
    const tinygltf::Camera& g = m.cameras[std::size_t(c)];
    SceneCamera x;
    x.name = !g.name.empty() ? g.name : !m.nodes[n].name.empty() ? m.nodes[n].name : "camera " + std::to_string(c);
    x.node = int(n);
    x.perspective = g.type != "orthographic";
    if (x.perspective) {
      if (g.perspective.yfov > 0) x.yfov = float(g.perspective.yfov);
      x.aspect = float(g.perspective.aspectRatio);
      if (g.perspective.znear > 0) x.znear = float(g.perspective.znear);
      x.zfar = float(g.perspective.zfar);
    } else {
      if (g.orthographic.ymag > 0) x.ymag = float(g.orthographic.ymag);
      x.znear = float(g.orthographic.znear);
      x.zfar = float(g.orthographic.zfar);
    }
    out.push_back(x);
  }
  return out;
}

}  // namespace pm
