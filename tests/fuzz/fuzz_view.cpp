// libFuzzer target: a file opened exactly as pmview opens it (pmview::load_model, the viewer's
// model without GL), then a few frames of what the viewer does with it: poses from the first clip
// and LOD updates at a sweep of distances, in every LOD mode.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "view_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path =
      (std::filesystem::temp_directory_path() / ("skelpm_fuzz_view_" + std::to_string(getpid()) + ".glb")).string();
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), std::streamsize(size));
  std::string error, note;
  pm::LoadOptions options;
  options.memory_budget = std::size_t(64) << 20;  // well under libFuzzer's 2 GB RSS limit
  std::unique_ptr<pmview::ViewModel> model = pmview::load_model(path, 0.3f, &error, &note, options);
  if (!model) {
    if (error.empty()) __builtin_trap();
    return 0;
  }
  pmview::LodSettings lod;
  const pmview::LodMode modes[] = {pmview::LodMode::kAuto, pmview::LodMode::kLevel, pmview::LodMode::kTriangles,
                                   pmview::LodMode::kFull};
  for (int frame = 0; frame < 8; ++frame) {
    model->set_pose(model->scene().clips.empty() ? -1 : 0, 0.1f * float(frame));
    lod.mode = modes[frame % 4];
    lod.value = std::size_t(frame) * 3;
    lod.geomorph = frame % 2 == 0;
    model->update_lod(lod, model->radius() * float(1 << frame), 1.0f / 30.0f);
    if (model->triangles() > model->full_triangles()) __builtin_trap();
  }
  return 0;
}
