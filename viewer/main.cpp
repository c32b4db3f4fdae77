// pmview FILE: the window (GLFW + Dear ImGui inspector) or --headless (OSMesa).
#include <cstdio>

#include "app.h"

namespace pmview {
int run_window(const Options& o);  // window.cpp
}

int main(int argc, char** argv) {
  pmview::Options o;
  bool help = false;
  std::string error;
  if (!pmview::parse_options(argc, argv, &o, &help, &error)) {
    std::fprintf(stderr, "pmview: %s\n%s", error.c_str(), pmview::usage().c_str());
    return 1;
  }
  if (help) {
    std::printf("%s", pmview::usage().c_str());
    return 0;
  }
  if (!o.headless) return pmview::run_window(o);
  std::vector<pmview::FrameStats> stats;
  pmview::HeadlessSummary sum;
  if (!pmview::run_headless(o, &stats, &error, &sum)) {
    std::fprintf(stderr, "pmview: %s\n", error.c_str());
    return 1;
  }
  double draw = 0, wall = 0, lod = 0, tris = 0;
  for (auto& s : stats) draw += s.draw_ms, wall += s.draw_wall_ms, lod += s.lod_ms, tris += double(s.triangles);
  const double n = double(stats.size());
  std::printf("pmview: %zu frames %dx%d, mean %.0f triangles, draw %.3f ms (timer query) %.3f ms (wall), LOD update %.4f ms per frame\n",
              stats.size(), o.width, o.height, tris / n, draw / n, wall / n, lod / n);
  if (o.instances > 1)
    std::printf("pmview: %d instances; per instance %zu bytes CPU (LOD state, pose) + %zu bytes GPU (index buffer); "
                "%zu bytes GPU shared (vertex buffers)\n",
                o.instances, sum.instance_cpu_bytes, sum.instance_gpu_bytes, sum.shared_gpu_bytes);
  return 0;
}
