// pmview's command line, the model loader and the headless run (shared by main and the tests).
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "renderer.h"
#include "view_model.h"

namespace pmview {

struct Options {
  std::string file;
  bool headless = false;
  int frames = 120;
  float distance_a = 3.0f, distance_b = 3.0f;  // bounding radii from the centre
  bool orbit = false;
  LodSettings lod;
  int width = 640, height = 480;
  std::string clip;                  // name; empty = first clip, "none" = rest pose
  std::string capture;               // CSV path
  std::string screenshot;            // PNG path (last frame), or a pattern with %d with screenshot_every
  int screenshot_every = 0;
  float tau = 1.0f;                  // pixels
  float geomorph_seconds = 0.3f;
  bool wireframe = false;
  Shading shading = Shading::kShaded;
  float fps = 30.0f;                 // headless time step
};

// Parses argv; on a bad option returns false with *error; `-h` sets *help.
bool parse_options(int argc, char** argv, Options* o, bool* help, std::string* error);
std::string usage();

// A container (or, failing that, a plain glTF drawn at full detail).
// FILE for frame `frame`: the first "%d" of `pattern` replaced by the frame number.
std::string numbered_path(const std::string& pattern, int frame);

// Clip index for a name ("" = 0 when there are clips, "none" = -1); -2 when not found.
int find_clip(const pm::Scene& scene, const std::string& name);

// Distance from the camera to the model used for LOD selection: to the bounding sphere's surface.
float lod_distance(const ViewModel& model, const Camera& camera);

struct FrameStats {
  float time = 0, distance = 0;
  std::size_t level = 0, triangles = 0, vsplits = 0;
  double lod_ms = 0, draw_ms = 0, draw_wall_ms = 0;  // draw_ms: GL timer query; wall: submit to glFinish
};

// Runs --headless: renders o.frames frames through OSMesa, writes the capture and screenshots.
// Returns the per-frame stats; false with *error on failure.
bool run_headless(const Options& o, std::vector<FrameStats>* stats, std::string* error);

bool write_png(const std::string& path, int width, int height, const std::vector<uint8_t>& rgba);

}  // namespace pmview
