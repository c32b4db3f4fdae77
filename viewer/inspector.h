// The inspector panel (Dear ImGui), docked on the right of the window: LOD mode and level, the
// error plot, stats, colourings, A/B, clips and poses. It edits InspectorState; the window applies
// what changed.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "app.h"
#include "overlays.h"
#include "pm/cameras.h"

namespace pmview {

// A stream's progress (pmview --stream, a URL) for the panel.
struct StreamPanel {
  bool on = false, ended = false, whole = false;
  uint64_t bytes = 0, total = 0, first_bytes = 0;
  std::size_t level = 0, max_level = 0;
  double first_s = -1;  // time to the first frame (s since the stream started), -1 before
  double elapsed_s = 0;
  std::string message, note;
};

struct InspectorState {
  DrawOptions draw;
  StreamPanel stream;
  bool highlight = false;   // mark the next collapse
  bool skeleton = false, split = false, difference = false, panel = true, panel_collapsed = false;
  bool paused = false, loop = true;  // loop off: the clip stops on its last frame
  bool grid = false;
  MouseScheme mouse = MouseScheme::kSkelpm;
  int camera = -1;  // the glTF camera looked through (pm::scene_cameras index), -1: the orbit camera
  // Morph weights set in the panel, per node: they replace the animation's.
  std::map<int, std::vector<float>> morph_override;
  int clip = -1, pose_index = -1, fixed_level = 0;
  float time = 0, speed = 1;
  double frame_ms = 0, draw_ms = 0, difference_fraction = 0;
  float build_progress = -1;  // a build running: 0..1
  std::string notice;
  // Out: the panel asked for fixed-level mode (slider, buttons) or another LOD mode (0 auto,
  // 1 fixed level, 2 full).
  bool fixed_changed = false;
  int lod_mode_changed = -1;
  // Out: buttons the window acts on (as Z, Home and F11 do).
  bool frame_collapse = false, home = false, toggle_fullscreen = false, clip_changed = false;
};

struct InspectorFrame {
  Crowd& crowd;
  LodSettings& lod;
  const Camera& camera;
  float lod_distance;  // of the first model
  int width, height, panel_width;
  const Renderer& renderer;
  std::size_t reference_gpu_bytes;  // the A/B original's renderer
  const NextCollapse& collapse;
  const std::vector<pm::SceneCamera>& cameras;
  bool fullscreen;
};

void inspector(const InspectorFrame& f, InspectorState* s);

// The stream's lines (bytes, level, time to first frame, its message); also drawn before anything
// is drawable, in the window's waiting panel.
void stream_lines(const StreamPanel& s);

// The colourings in the order M cycles them.
Shading next_shading(Shading s);

}  // namespace pmview
