// libFuzzer target: the glTF import path on arbitrary bytes (.glb or .gltf text). Every input must
// come back as a Scene or an Error; ASan/UBSan catch the rest.
#include <cstddef>
#include <cstdint>

#include "pm/gltf_import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  pm::LoadOptions options;
  options.memory_budget = std::size_t(64) << 20;  // well under libFuzzer's 2 GB RSS limit
  auto scene = pm::load_scene_from_memory(data, size, "fuzz.glb", options);
  if (!scene && scene.error().message.empty()) __builtin_trap();  // errors must say something
  return 0;
}
