// Writes a benchmark model subdivided n times (each triangle split in four, weights and uvs
// interpolated) as a plain skinned glTF, for whole-process timings against other tools:
//   build-dev/bench/pm_subdivide Testwuson 2 /tmp/wuson60k.glb     (59712 triangles)
// MODEL is "hand" or a tests/data/models name, as in bench_models.h.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <vector>

#include "pm/build.h"
#include "pm/container.h"
#include "bench_models.h"

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s MODEL LEVELS OUT.glb\n", argv[0]);
    return 2;
  }
  try {
    pm::Scene s = pm::bench::load_model(argv[1]);
    const int times = std::atoi(argv[2]);
    for (int i = 0; i < times; ++i) s = pm::bench::subdivided(s);
    // No collapse: the finest level is the subdivided mesh itself, written as it is.
    pm::BuildOptions o;
    o.max_collapses = 0;
    o.poses.frames_per_clip = 0;
    o.poses.extremes = 0;
    auto r = pm::build_progressive_meshes(s, o);
    if (!r) throw std::runtime_error(r.error().message);
    const std::vector<std::size_t> levels(r->domains.size(), 0);
    auto w = pm::write_single_level(s, *r, levels, argv[3]);
    if (!w) throw std::runtime_error(w.error().message);
    std::size_t triangles = 0;
    for (const auto& d : r->domains) triangles += d.face_count();
    std::printf("%s: %zu triangles\n", argv[3], triangles);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 1;
  }
  return 0;
}
