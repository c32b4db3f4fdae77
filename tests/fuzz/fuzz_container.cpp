// libFuzzer target: the PM container reader, then the LodState cursor on every stream that passes
// validation, walked by a random level sequence (seeded from the input) and compared with
// level_mesh() computed from scratch.
#include <cstddef>
#include <cstdint>
#include <random>

#include "pm/container.h"
#include "pm/lod_state.h"

namespace {

void check(bool ok) {
  if (!ok) __builtin_trap();
}

void walk(const pm::ProgressiveMesh& mesh, uint64_t seed) {
  pm::LodState lod(mesh);
  std::mt19937_64 rng(seed);
  const std::size_t top = mesh.vsplit_count();
  for (int step = 0; step < 24; ++step) {
    switch (rng() % 4) {
      case 0: lod.refine(std::size_t(rng() % (top + 2))); break;
      case 1: lod.coarsen(std::size_t(rng() % (top + 2))); break;
      case 2: lod.set_level(std::size_t(rng() % (top + 1))); break;
      default: lod.set_level(step % 2 ? top : 0); break;
    }
    check(lod.level() <= top);
    const pm::LevelMesh expected = pm::level_mesh(mesh, lod.level());
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      const pm::PmPrimitive& prim = mesh.primitives[p];
      check(lod.active_faces(p) == expected.active_faces[p]);
      const std::size_t begin = 3 * std::size_t(prim.face_begin), end = begin + 3 * std::size_t(lod.active_faces(p));
      for (std::size_t c = begin; c < end; ++c) {
        check(lod.indices()[c] == expected.indices[c]);
        check(lod.indices()[c] >= prim.wedge_begin && lod.indices()[c] - prim.wedge_begin < prim.wedge_count);
      }
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  pm::LoadOptions options;
  options.memory_budget = std::size_t(64) << 20;
  auto container = pm::load_container_from_memory(data, size, "fuzz.glb", options);
  if (!container) {
    check(!container.error().message.empty());
    return 0;
  }
  uint64_t seed = 1469598103934665603ull;  // FNV-1a of the input
  for (size_t i = 0; i < size; ++i) seed = (seed ^ data[i]) * 1099511628211ull;
  for (const pm::ProgressiveMesh& mesh : container->domains) walk(mesh, seed);
  return 0;
}
