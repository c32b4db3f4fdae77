// Builds a progressive mesh with the installed skelpm and walks it: the public API end to end.
#include <cstdio>

#include "pm/build.h"
#include "pm/gltf_import.h"
#include "pm/lod_state.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer model.glb\n");
    return 2;
  }
  auto scene = pm::load_scene(argv[1]);
  if (!scene) {
    std::fprintf(stderr, "consumer: %s\n", scene.error().message.c_str());
    return 1;
  }
  pm::BuildOptions options;
  options.poses.frames_per_clip = 0;
  options.poses.extremes = 0;
  options.max_collapses = 500;
  auto result = pm::build_progressive_meshes(*scene, options);
  if (!result) {
    std::fprintf(stderr, "consumer: %s\n", result.error().message.c_str());
    return 1;
  }
  const pm::ProgressiveMesh& mesh = result->domains.at(0);
  pm::LodState lod(mesh);
  const std::size_t coarse = lod.triangle_count();
  lod.set_level(lod.max_level());
  std::printf("consumer: %zu -> %zu triangles over %zu splits\n", coarse, lod.triangle_count(), lod.max_level());
  return lod.triangle_count() == mesh.face_count() && coarse < mesh.face_count() ? 0 : 1;
}
