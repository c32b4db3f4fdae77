// pmview's command line, the model loader and the headless run (shared by main and the tests).
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "renderer.h"
#include "view_model.h"

namespace pmview {

// Which mouse button does what in the window. kSkelpm: left orbit, middle pan, right dolly;
// kThree (three.js OrbitControls, the Khronos Sample Viewer, Babylon): left orbit, right pan,
// middle dolly. The wheel dollies in both.
enum class MouseScheme { kSkelpm, kThree };

struct Options {
  std::string file;
  bool headless = false;
  int frames = 120;
  float distance_a = 3.0f, distance_b = 3.0f;  // bounding radii from the centre
  bool orbit = false;
  LodSettings lod;
  int width = 1280, height = 720;
  int instances = 1;                 // a crowd of copies on a square grid
  std::string clip;                  // name (any case); empty = first clip, "none" = rest pose
  bool list_clips = false;           // print the clips and quit
  std::string capture;               // CSV path
  std::string screenshot;            // PNG path (last frame), or a pattern with %d with screenshot_every
  int screenshot_every = 0;
  float tau = 1.0f;                  // pixels
  float geomorph_seconds = 0.3f;
  bool wireframe = false;
  Shading shading = Shading::kMaterial;
  float fps = 30.0f;                 // headless time step
  std::string window_shot;           // window: write the 3D view here after --frames frames, then quit
  bool frames_given = false;
  float exposure = 0.0f;             // stops (the linear colour is scaled by 2^exposure)
  ToneMap tone_map = ToneMap::kNeutral;
  bool grid = false;                 // the ground grid
  bool fullscreen = false;           // window: start full screen on the primary monitor
  MouseScheme mouse = MouseScheme::kSkelpm;
  // Streaming (stream_model.h): the file as if it arrived at stream_rate bytes per second (0: read
  // at once), or FILE an http:// URL (then stream_rate caps the rate, 0: as fast as it comes).
  double stream_rate = 0;
  double stream_timeout = 10;        // a URL: no byte for this long ends the stream
  bool streaming() const;
};

// Parses argv; on a bad option returns false with *error; `-h` sets *help.
bool parse_options(int argc, char** argv, Options* o, bool* help, std::string* error);
std::string usage();

// A container (or, failing that, a plain glTF drawn at full detail).
// FILE for frame `frame`: the first "%d" of `pattern` replaced by the frame number.
std::string numbered_path(const std::string& pattern, int frame);

// Clip index for a name ("" = 0 when there are clips, "none" = -1); -2 when not found.
int find_clip(const pm::Scene& scene, const std::string& name);
// "'walk' (2 s), 'run' (1 s)": the clips for a message or --list-clips.
std::string clip_list(const pm::Scene& scene);
// The message for a --clip that names none of the file's clips.
std::string unknown_clip(const pm::Scene& scene, const std::string& name);

// Distance from the camera to the model used for LOD selection: to the bounding sphere's surface.
float lod_distance(const ViewModel& model, const Camera& camera);

// N instances of one model on a square grid 2.5 bounding radii apart, each with its own LodState
// (and no Geomorph when N > 1, so the renderer shares one vertex buffer per domain), its clip time
// offset by a golden-ratio fraction of the clip.
struct Crowd {
  std::vector<std::unique_ptr<ViewModel>> models;
  std::vector<float> time_offsets;  // fractions of the clip, [0, 1)
  // The sphere the camera frames (--distance is in its radii): the whole crowd over the clip's
  // frames once frame_clip() has run, the rest pose before.
  glm::vec3 center{0};
  float radius = 1;
  float floor = -1;   // the lowest y over those frames
  float spacing = 0;  // grid step (0 for one model)
  std::vector<ViewModel*> list() const;
  // Frames the crowd over clip's frames (sampled; clip < 0: the rest pose).
  void frame_clip(int clip);
  // Poses every instance at time t of clip (clip < 0: rest pose).
  void set_pose(int clip, float t);
  // Updates every instance's level for its own distance; returns the splits + collapses.
  std::size_t update_lod(const LodSettings& lod, const Camera& camera, float dt);
  std::size_t triangles() const;
  std::size_t level() const;  // sum over instances and domains
  std::size_t morphing() const;  // instances with a geomorph in flight
};

// A stream's framing as the model grows: its first levels can be a fraction of the model (Fox's
// first is 4 of its 576 triangles). A rebuilt model, fresh from make_crowd (framed in its rest
// pose), is framed anew (frame_clip) when its rest-pose sphere moved by more than 5% of the
// radius from that of the model last framed, and once the whole file has arrived, so that the
// stream ends framed as the opened file starts; else it takes `kept`, the framing shown so far.
// The rest-pose test costs one pass over the vertices; frame_clip samples the clip 24 times.
// Returns whether the model was framed anew.
struct StreamFraming {
  Sphere rest;  // of the model last framed; radius 0 before the first
  bool frame(Crowd& crowd, const Sphere& kept, int clip, bool whole);
};

// The default view of a crowd at `radii` of its framing sphere: the front, slightly above for one
// model; a crowd from above at 33 degrees, so the figures behind show.
Camera home_camera(const Crowd& crowd, float radii);
// DrawOptions::grid for the crowd: under its lowest point, lines 1, 2 or 5 x 10^k apart, about a
// fifth of its radius.
glm::vec4 ground_grid(const Crowd& crowd);
Crowd make_crowd(std::unique_ptr<ViewModel> model, int instances);

// CPU bytes one instance holds for itself (index buffers, face values, pose, geomorph arrays).
std::size_t instance_cpu_bytes(const ViewModel& model);

struct FrameStats {
  float time = 0, distance = 0;  // distance: world units (the capture also gives it in radii)
  std::size_t level = 0, triangles = 0, vsplits = 0;  // sums over the crowd
  std::size_t morphing = 0;  // instances with a geomorph in flight
  double lod_ms = 0, draw_ms = 0, draw_wall_ms = 0;  // draw_ms: GL timer query; wall: submit to glFinish
};

// Runs --headless: renders o.frames frames through OSMesa, writes the capture and screenshots.
// Returns the per-frame stats; false with *error on failure.
struct HeadlessSummary {
  std::size_t instance_cpu_bytes = 0, instance_gpu_bytes = 0, shared_gpu_bytes = 0;
  // Streaming: when the first model was drawn (stream time, bytes), what arrived, the level at the
  // end, and why the stream stopped short (empty when it completed).
  bool streamed = false;
  double first_time = -1;
  uint64_t first_bytes = 0, bytes = 0, total = 0;
  std::size_t level = 0, max_level = 0;
  std::string message, note;
};
bool run_headless(const Options& o, std::vector<FrameStats>* stats, std::string* error, HeadlessSummary* summary = nullptr);
// --list-clips: the scene with o.file's clips. A URL is read only until its clips are in (the head
// of a streamable container, --stream-timeout bounding a stall), any other file loaded whole.
bool read_clips(const Options& o, pm::Scene* scene, std::string* error);

bool write_png(const std::string& path, int width, int height, const std::vector<uint8_t>& rgba);

}  // namespace pmview
