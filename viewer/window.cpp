// The windowed viewer: GLFW (OpenGL 3.3 core) + the Dear ImGui inspector docked on the right.
#include <glad/gl.h>  // before GLFW, which would include the system GL header
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>

#include "app.h"
#include "inspector.h"
#include "overlays.h"
#include "pm/build.h"
#include "pm/cameras.h"
#include "pm/container.h"
#include "pm/poses.h"
#include "stream_model.h"

namespace pmview {
namespace {

class GlfwContext final : public GlContext {
 public:
  explicit GlfwContext(GLFWwindow* w) : w_(w) {}
  GlLoader loader() const override { return reinterpret_cast<GlLoader>(&glfwGetProcAddress); }
  int width() const override {
    int w, h;
    glfwGetFramebufferSize(w_, &w, &h);
    return w;
  }
  int height() const override {
    int w, h;
    glfwGetFramebufferSize(w_, &w, &h);
    return h;
  }
  void present() override { glfwSwapBuffers(w_); }

 private:
  GLFWwindow* w_;
};

struct KeyPress {
  int key, mods;
};

struct Input {
  double mx = 0, my = 0;
  float wheel = 0;
  std::vector<std::string> dropped;  // files dropped on the window since the last frame
  std::vector<KeyPress> keys;        // keys pressed (and repeated) since the last frame
};

// Builds a plain glTF's progressive meshes on a worker thread through the library; the window
// then shows them over the same scene (its document, so external images still resolve).
class Builder {
 public:
  ~Builder() {
    if (thread_.joinable()) thread_.join();
  }
  void start(pm::Scene scene) {
    if (thread_.joinable()) thread_.join();
    done_ = false;
    progress_ = 0;
    thread_ = std::thread([this, s = std::move(scene)]() mutable {
      auto t0 = std::chrono::steady_clock::now();
      pm::BuildOptions bo;
      bo.progress = [this](std::size_t done, std::size_t most) { progress_ = most ? float(double(done) / double(most)) : 0.0f; };
      auto r = pm::build_progressive_meshes(s, bo);
      std::lock_guard<std::mutex> lock(m_);
      if (r) {
        char buf[128];
        std::snprintf(buf, sizeof buf, "built a progressive mesh in %.0f ms",
                      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        message_ = buf;
        // What pmbuild would warn about: why the PM's finest level can have fewer triangles than the file.
        std::size_t degenerate = 0;
        for (const pm::DomainStats& st : r->stats) degenerate += st.degenerate_dropped;
        if (degenerate) warnings_ += " " + std::to_string(degenerate) + " degenerate triangles (two corners on one vertex) removed.";
        for (const std::string& w : r->warnings) warnings_ += " " + (w.size() > 160 ? w.substr(0, 157) + "..." : w);
        result_ = std::make_unique<pm::Container>(pm::Container{std::move(s), std::move(r->domains), std::move(r->poses)});
      } else {
        message_ = "build failed: " + r.error().message;
      }
      done_ = true;
    });
  }
  bool running() const { return thread_.joinable() && !done_; }
  float progress() const { return progress_; }
  // When a build has finished: true once, with its container (null on failure), a message and
  // the build's warnings.
  bool finished(std::unique_ptr<pm::Container>* result, std::string* message, std::string* warnings) {
    if (!thread_.joinable() || !done_) return false;
    thread_.join();
    std::lock_guard<std::mutex> lock(m_);
    *result = std::move(result_);
    *message = message_;
    *warnings = std::move(warnings_);
    warnings_.clear();
    return true;
  }

 private:
  std::thread thread_;
  std::atomic<bool> done_{false};
  std::atomic<float> progress_{0};
  std::mutex m_;
  std::unique_ptr<pm::Container> result_;
  std::string message_, warnings_;
};

// One opened file: the crowd drawn (one model unless --instances) and, for A/B, the same model at
// full detail drawn by a second renderer.
struct Session {
  std::string path;
  Crowd crowd;
  std::unique_ptr<ViewModel> reference;
  bool plain = false;  // a glTF without the extension (drawn as is until the build finishes)
};

// Opens `path`: a container, or a plain glTF (then *plain is set and the scene is returned for
// building). False with *error when the file cannot be read at all.
Session make_session(const std::string& path, std::unique_ptr<ViewModel> m, bool plain, const Options& o) {
  Session n;
  n.path = path;
  n.plain = plain;
  n.reference = std::make_unique<ViewModel>(m->shared_container(), -1.0f);
  n.crowd = make_crowd(std::move(m), o.instances);
  return n;
}

bool open_file(const std::string& path, const Options& o, Session* s, pm::Scene* plain_scene, std::string* error) {
  // The one load path (load_model -> pm::open_model): a file that lists the extension and fails
  // validation is an error, never shown at full detail as plain glTF.
  std::unique_ptr<ViewModel> m = load_model(path, o.geomorph_seconds, error);
  if (!m) return false;
  const bool plain = m->domains().empty();
  if (plain) *plain_scene = m->scene();
  *s = make_session(path, std::move(m), plain, o);
  return true;
}

bool same_view(const Camera& a, const Camera& b) {
  return a.target == b.target && a.pan == b.pan && a.distance == b.distance && a.yaw == b.yaw && a.pitch == b.pitch && a.fovy == b.fovy;
}

// F: the framing sphere in view at `radii`, the angles kept; pressed again with nothing moved
// since (`last`: the view the last F gave), the home view's angles too. Returns the new view.
Camera frame_camera(const Camera& cam, const Crowd& crowd, float radii, const Camera* last) {
  const Camera home = home_camera(crowd, radii);
  if (last && same_view(cam, *last)) return home;
  Camera c = cam;
  c.target = home.target;
  c.pan = home.pan;
  c.distance = home.distance;
  c.fovy = home.fovy;
  return c;
}

// The view through glTF camera `c` (on its node as posed now) as the orbit camera's parameters:
// the eye at the node, looking down its -Z, the target where that line passes the model.
void look_through(Camera* cam, const pm::SceneCamera& c, const ViewModel& model) {
  const glm::mat4& m = model.node_globals().at(std::size_t(c.node));
  const glm::vec3 eye(m[3]), forward = -glm::normalize(glm::vec3(m[2]));
  const float d = std::max(glm::dot(model.center() - eye, forward), 0.1f * model.radius());
  cam->target = eye + d * forward;
  cam->pan = glm::vec2(0);
  cam->distance = d;
  cam->pitch = std::asin(std::clamp(-forward.y, -1.0f, 1.0f));
  cam->yaw = std::atan2(-forward.x, -forward.z);
  cam->fovy = c.perspective ? c.yfov : 2.0f * std::atan(c.ymag / d);
}

// Z: the next collapse at the middle of the view, near enough to see its faces.
void frame_collapse(Camera* cam, const NextCollapse& c, float model_radius) {
  if (!c.any) return;
  cam->target = c.where.center;
  cam->pan = glm::vec2(0);
  cam->distance = std::max(8.0f * c.where.radius, 0.08f * model_radius);
}

// Mouse drags by the scheme (shift + left drag pans in both); true when one moved the camera.
bool drag_camera(GLFWwindow* win, const Input& in, double x, double y, MouseScheme scheme, int view_height, Camera* cam) {
  enum class Drag { kNone, kOrbit, kPan, kDolly } drag = Drag::kNone;
  const bool shift = glfwGetKey(win, GLFW_KEY_LEFT_SHIFT) == GLFW_PRESS || glfwGetKey(win, GLFW_KEY_RIGHT_SHIFT) == GLFW_PRESS;
  if (glfwGetMouseButton(win, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS) drag = shift ? Drag::kPan : Drag::kOrbit;
  else if (glfwGetMouseButton(win, GLFW_MOUSE_BUTTON_MIDDLE) == GLFW_PRESS) drag = scheme == MouseScheme::kThree ? Drag::kDolly : Drag::kPan;
  else if (glfwGetMouseButton(win, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS) drag = scheme == MouseScheme::kThree ? Drag::kPan : Drag::kDolly;
  const float dx = float(x - in.mx), dy = float(y - in.my);
  if (drag == Drag::kNone || (dx == 0 && dy == 0)) return false;
  if (drag == Drag::kOrbit) {
    cam->yaw -= dx * 0.01f;
    cam->pitch = std::clamp(cam->pitch + dy * 0.01f, -1.5f, 1.5f);
  } else if (drag == Drag::kPan) {  // the point under the cursor follows it (at the target's depth)
    const float per_px = 2.0f * cam->distance * std::tan(0.5f * cam->fovy) / float(std::max(1, view_height));
    cam->pan += glm::vec2(-dx, dy) * per_px;
  } else {
    cam->distance *= std::exp(dy * 0.01f);
  }
  return true;
}

// F11: full screen on the primary monitor, or back to the window it was (saved: x, y, w, h).
void toggle_fullscreen(GLFWwindow* win, int saved[4]) {
  if (glfwGetWindowMonitor(win)) {
    glfwSetWindowMonitor(win, nullptr, saved[0], saved[1], saved[2], saved[3], 0);
    return;
  }
  GLFWmonitor* monitor = glfwGetPrimaryMonitor();
  const GLFWvidmode* mode = monitor ? glfwGetVideoMode(monitor) : nullptr;
  if (!mode) return;
  glfwGetWindowPos(win, &saved[0], &saved[1]);
  glfwGetWindowSize(win, &saved[2], &saved[3]);
  glfwSetWindowMonitor(win, monitor, 0, 0, mode->width, mode->height, mode->refreshRate);
}

// The panel's morph weights over the animation's, on every instance and the A/B original.
void override_morphs(const InspectorState& ui, Session* session) {
  for (const auto& [node, weights] : ui.morph_override) {
    for (ViewModel* m : session->crowd.list()) m->set_morph_weights(node, weights);
    session->reference->set_morph_weights(node, weights);
  }
}

std::string next_screenshot_name() {
  for (int i = 1;; ++i) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "pmview-%03d.png", i);
    if (!std::filesystem::exists(buf)) return buf;
  }
}

}  // namespace

int run_window(const Options& opt) {
  Options o = opt;
  if (!glfwInit()) {
    std::fprintf(stderr, "pmview: glfwInit failed (no display?); try --headless\n");
    return 1;
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  GLFWmonitor* monitor = o.fullscreen ? glfwGetPrimaryMonitor() : nullptr;
  const GLFWvidmode* mode = monitor ? glfwGetVideoMode(monitor) : nullptr;
  GLFWwindow* win = glfwCreateWindow(mode ? mode->width : o.width, mode ? mode->height : o.height, ("pmview " + o.file).c_str(),
                                     mode ? monitor : nullptr, nullptr);
  int windowed[4] = {0, 0, o.width, o.height};  // where F11 goes back to
  if (!win) {
    std::fprintf(stderr, "pmview: cannot open a GL 3.3 core window; try --headless\n");
    glfwTerminate();
    return 1;
  }
  glfwMakeContextCurrent(win);
  glfwSwapInterval(o.window_shot.empty() ? 1 : 0);
  GlfwContext ctx(win);
  std::string error;
  Session session;
  pm::Scene plain_scene;
  Builder builder;
  Renderer r, ref_renderer;
  // A stream (--stream, a URL) opens its source here and draws from its first level on.
  std::unique_ptr<StreamModel> stream;
  bool opened = false;
  if (o.streaming()) {
    std::unique_ptr<ByteSource> source = open_source(o.file, o.stream_rate, o.stream_timeout, &error);
    opened = source && r.init(ctx, &error) && ref_renderer.init(ctx, &error);
    if (opened) stream = std::make_unique<StreamModel>(std::move(source), o.file, o.geomorph_seconds);
  } else {
    opened = open_file(o.file, o, &session, &plain_scene, &error) && r.init(ctx, &error) && ref_renderer.init(ctx, &error);
  }
  const double stream_t0 = glfwGetTime();
  StreamPanel stream_panel;
  auto stream_status = [&]() {
    stream_panel.on = true;
    stream_panel.bytes = stream->bytes();
    stream_panel.total = stream->total();
    stream_panel.level = stream->level();
    stream_panel.max_level = stream->max_level();
    stream_panel.ended = stream->ended();
    stream_panel.whole = stream->whole();
    stream_panel.message = stream->message();
    stream_panel.note = stream->note();
    stream_panel.elapsed_s = glfwGetTime() - stream_t0;
  };
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // the panel is docked every frame: nothing to remember
  // Thin, translucent slider handles: the value is drawn over the handle, and a full-height
  // block hid the digits under it ("14|3|4").
  ImGui::GetStyle().GrabMinSize = 4.0f;
  ImGui::GetStyle().Colors[ImGuiCol_SliderGrab].w = 0.6f;
  ImGui_ImplGlfw_InitForOpenGL(win, true);
  ImGui_ImplOpenGL3_Init("#version 330 core");
  auto close_window = [&] {
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    glfwDestroyWindow(win);
    glfwTerminate();
  };
  if (opened && stream) {
    // Until the first level arrived: the stream's lines alone (by the wall clock).
    const auto clear = reinterpret_cast<void (*)(unsigned)>(glfwGetProcAddress("glClear"));
    while (!glfwWindowShouldClose(win) && glfwGetKey(win, GLFW_KEY_ESCAPE) != GLFW_PRESS) {
      if (stream->update(glfwGetTime() - stream_t0)) break;
      stream_status();
      if (stream->ended()) break;
      glfwWaitEventsTimeout(0.02);
      ImGui_ImplOpenGL3_NewFrame();
      ImGui_ImplGlfw_NewFrame();
      ImGui::NewFrame();
      ImGui::SetNextWindowPos(ImVec2(10, 10));
      ImGui::SetNextWindowSize(ImVec2(std::min(float(o.width) - 20, 640.0f), 0));
      ImGui::Begin("streaming", nullptr, ImGuiWindowFlags_NoCollapse);
      ImGui::TextWrapped("%s", o.file.c_str());
      stream_lines(stream_panel);
      ImGui::End();
      ImGui::Render();
      if (clear) clear(0x00004000);
      ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
      ctx.present();
    }
    std::unique_ptr<ViewModel> m = stream->take_model();
    if (!m) {
      opened = false;
      error = stream->message().empty() ? o.file + ": the stream ended before a drawable level arrived" : stream->message();
      if (glfwWindowShouldClose(win) || glfwGetKey(win, GLFW_KEY_ESCAPE) == GLFW_PRESS) error.clear();  // closed while waiting
    } else {
      const bool plain = m->domains().empty();
      if (plain) plain_scene = m->scene();
      session = make_session(o.file, std::move(m), plain, o);
      stream_panel.first_s = glfwGetTime() - stream_t0;
      stream_panel.first_bytes = stream->first_bytes();
      stream_status();
    }
  }
  if (!opened && error.empty()) {  // the window closed while the stream had nothing to show
    close_window();
    return 0;
  }
  if (!opened) {
    // The reader's message on screen (and on stderr), until the window is closed: a damaged file
    // is never shown as if it were sound.
    std::fprintf(stderr, "pmview: %s\n", error.c_str());
    const auto clear = reinterpret_cast<void (*)(unsigned)>(glfwGetProcAddress("glClear"));
    // glfwGetKey, not ImGui::IsKeyPressed(ImGuiKey_Escape): Dear ImGui 1.86 takes a native key code there.
    while (!glfwWindowShouldClose(win) && glfwGetKey(win, GLFW_KEY_ESCAPE) != GLFW_PRESS) {
      glfwWaitEventsTimeout(0.1);
      ImGui_ImplOpenGL3_NewFrame();
      ImGui_ImplGlfw_NewFrame();
      ImGui::NewFrame();
      ImGui::SetNextWindowPos(ImVec2(10, 10));
      ImGui::SetNextWindowSize(ImVec2(float(o.width) - 20, 0));
      ImGui::Begin("cannot show this file", nullptr, ImGuiWindowFlags_NoCollapse);
      ImGui::TextWrapped("%s", error.c_str());
      ImGui::TextUnformatted("Esc or close the window to quit.");
      ImGui::End();
      ImGui::Render();
      if (clear) clear(0x00004000);  // GL_COLOR_BUFFER_BIT (glad may not be loaded without a renderer)
      ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
      ctx.present();
    }
    close_window();
    return 1;
  }
  std::string notice;
  auto after_open = [&]() {
    r.images_pending = ref_renderer.images_pending = stream && !stream->whole();  // a stream's images come last
    r.upload(session.crowd.list());
    ref_renderer.upload(*session.reference);
    if (session.plain) {
      notice = "Plain glTF (no SKELPM_progressive_mesh): drawn as is while a progressive mesh is built.";
      builder.start(plain_scene);
    }
  };
  after_open();

  Input in;
  glfwSetWindowUserPointer(win, &in);
  glfwSetScrollCallback(win, [](GLFWwindow* w, double, double dy) {
    ImGui_ImplGlfw_ScrollCallback(w, 0, dy);
    if (!ImGui::GetIO().WantCaptureMouse) static_cast<Input*>(glfwGetWindowUserPointer(w))->wheel += float(dy);
  });
  // Keys arrive by callback (a press and release within one frame still counts), then go to ImGui.
  glfwSetKeyCallback(win, [](GLFWwindow* w, int key, int scancode, int action, int mods) {
    ImGui_ImplGlfw_KeyCallback(w, key, scancode, action, mods);
    if (action != GLFW_RELEASE && !ImGui::GetIO().WantTextInput) static_cast<Input*>(glfwGetWindowUserPointer(w))->keys.push_back({key, mods});
  });
  glfwSetDropCallback(win, [](GLFWwindow* w, int count, const char** paths) {
    auto* input = static_cast<Input*>(glfwGetWindowUserPointer(w));
    for (int i = 0; i < count; ++i) input->dropped.push_back(paths[i]);
  });

  InspectorState ui;
  ui.draw.shading = o.shading;
  ui.draw.wireframe = o.wireframe;
  ui.draw.exposure = o.exposure;
  ui.draw.tone_map = o.tone_map;
  ui.draw.heat_joint = heaviest_joint(*session.crowd.models[0]);
  ui.grid = o.grid;
  ui.mouse = o.mouse;
  ui.panel = o.window_shot.empty();  // the shot is the 3D view at --size, as headless draws it
  ui.clip = find_clip(session.crowd.models[0]->scene(), o.clip);
  if (ui.clip == -2) {
    std::fprintf(stderr, "pmview: %s: showing the rest pose\n", unknown_clip(session.crowd.models[0]->scene(), o.clip).c_str());
    ui.clip = -1;
  }
  StreamFraming framing;  // a stream's: the framing follows the model as it grows
  framing.frame(session.crowd, {}, ui.clip, !stream || stream->whole());
  Camera cam = home_camera(session.crowd, o.distance_a);
  Camera last_f;  // the view the last F gave (F again with nothing moved since: the home view)
  bool have_last_f = false;
  std::vector<pm::SceneCamera> cameras = pm::scene_cameras(session.crowd.models[0]->scene());
  double last = glfwGetTime();
  int frame = 0;
  unsigned diff_texture = 0;
  while (!glfwWindowShouldClose(win)) {
    glfwPollEvents();
    double now = glfwGetTime();
    float dt = float(now - last);
    last = now;
    ui.frame_ms = ui.frame_ms > 0 ? 0.9 * ui.frame_ms + 0.1 * dt * 1000.0 : dt * 1000.0;

    // A stream: the model rebuilt from what arrived (the clip time and the LOD settings stay; the
    // renderer uploads it anew). The framing follows the model as it grows (StreamFraming),
    // and so does the camera unless it was moved off the home view.
    if (stream && !stream->ended() && stream->update(now - stream_t0)) {
      std::unique_ptr<ViewModel> m = stream->take_model();
      const Sphere kept{session.crowd.center, session.crowd.radius, session.crowd.floor};
      const bool at_home = same_view(cam, home_camera(session.crowd, o.distance_a));
      const bool plain = m->domains().empty();
      if (plain) plain_scene = m->scene();
      if (!builder.running()) {
        const bool had_clips = !session.crowd.models[0]->scene().clips.empty();
        session = make_session(session.path, std::move(m), plain, o);
        if (!had_clips && !session.crowd.models[0]->scene().clips.empty()) {  // the clips arrived after the first levels
          ui.clip = find_clip(session.crowd.models[0]->scene(), o.clip);
          if (ui.clip == -2) ui.clip = 0;
        }
        if (framing.frame(session.crowd, kept, ui.clip, stream->whole()) && at_home) cam = home_camera(session.crowd, o.distance_a);
        after_open();
      }
    }
    if (stream) stream_status(), ui.stream = stream_panel;

    // Files: a drop opens one; a finished build replaces the plain model with its PM.
    std::unique_ptr<pm::Container> built;
    std::string message, warnings;
    if (builder.finished(&built, &message, &warnings)) {
      notice = message + warnings;
      if (built) {
        session = make_session(session.path, std::make_unique<ViewModel>(std::move(*built), o.geomorph_seconds), false, o);
        after_open();
        notice = message + " (" + std::to_string(session.crowd.models[0]->domains().size()) + " domains); now showing it." + warnings;
      }
    }
    if (!in.dropped.empty()) {
      std::string path = in.dropped.back();
      in.dropped.clear();
      Session s;
      if (builder.running()) {
        notice = "a build is running; drop again when it has finished";
      } else if (open_file(path, o, &s, &plain_scene, &error)) {
        stream.reset();  // a dropped file replaces the stream
        ui.stream = StreamPanel{};
        session = std::move(s);
        notice.clear();
        after_open();
        ui.draw.heat_joint = heaviest_joint(*session.crowd.models[0]);
        ui.clip = session.crowd.models[0]->scene().clips.empty() ? -1 : 0;
        ui.pose_index = -1;
        ui.camera = -1;
        ui.morph_override.clear();
        session.crowd.frame_clip(ui.clip);
        cam = home_camera(session.crowd, o.distance_a);
        cameras = pm::scene_cameras(session.crowd.models[0]->scene());
        glfwSetWindowTitle(win, ("pmview " + path).c_str());
      } else {
        notice = error;
      }
      continue;
    }

    ViewModel& model = *session.crowd.models[0];
    // Camera: the mouse by ui.mouse (a drag leaves a glTF camera's view), the wheel dollies.
    double x, y;
    glfwGetCursorPos(win, &x, &y);
    if (!ImGui::GetIO().WantCaptureMouse && drag_camera(win, in, x, y, ui.mouse, ctx.height(), &cam)) ui.camera = -1;
    cam.distance *= std::exp(-0.1f * in.wheel);
    cam.distance = std::clamp(cam.distance, 0.01f * model.radius(), 1000.0f * session.crowd.radius);
    in.wheel = 0;
    in.mx = x;
    in.my = y;

    const std::size_t levels = model.max_level(), current = model.level();
    auto enter_fixed = [&]() {  // fixed-level mode starts where the model is now
      if (o.lod.mode != LodMode::kLevel) ui.fixed_level = int(current);
      o.lod.mode = LodMode::kLevel;
    };
    bool screenshot = false;
    std::vector<KeyPress> keys;
    keys.swap(in.keys);
    const int clips = int(model.scene().clips.size()), clip_before = ui.clip;
    for (const KeyPress& press : keys) {
      const int key = press.key;
      switch (key) {
        case GLFW_KEY_ESCAPE: glfwSetWindowShouldClose(win, 1); break;
        case GLFW_KEY_SPACE: ui.paused = !ui.paused; break;
        case GLFW_KEY_RIGHT_BRACKET: if (clips) ui.clip = (ui.clip + 1) % clips; break;
        case GLFW_KEY_LEFT_BRACKET: if (clips) ui.clip = ui.clip <= 0 ? clips - 1 : ui.clip - 1; break;
        case GLFW_KEY_EQUAL: ui.speed *= 1.25f; break;
        case GLFW_KEY_MINUS: ui.speed /= 1.25f; break;
        case GLFW_KEY_L:  // auto -> fixed (at the level now) -> full -> auto
          if (o.lod.mode == LodMode::kAuto) enter_fixed();
          else o.lod.mode = o.lod.mode == LodMode::kLevel ? LodMode::kFull : LodMode::kAuto;
          break;
        case GLFW_KEY_G: o.lod.geomorph = !o.lod.geomorph; break;
        case GLFW_KEY_W: ui.draw.wireframe = !ui.draw.wireframe; break;
        case GLFW_KEY_C: ui.draw.shading = ui.draw.shading == Shading::kFaceLevel ? Shading::kMaterial : Shading::kFaceLevel; break;
        case GLFW_KEY_M: ui.draw.shading = next_shading(ui.draw.shading); break;
        case GLFW_KEY_K: ui.skeleton = !ui.skeleton; break;
        case GLFW_KEY_N: ui.highlight = !ui.highlight; break;
        case GLFW_KEY_B: ui.split = !ui.split; break;
        case GLFW_KEY_D: ui.difference = !ui.difference; break;
        case GLFW_KEY_H: ui.panel = !ui.panel; break;
        case GLFW_KEY_F:
          cam = frame_camera(cam, session.crowd, 3.0f, have_last_f ? &last_f : nullptr);
          last_f = cam, have_last_f = true, ui.camera = -1;
          break;
        case GLFW_KEY_HOME: cam = home_camera(session.crowd, o.distance_a), ui.camera = -1; break;
        case GLFW_KEY_Z: ui.frame_collapse = true; break;
        case GLFW_KEY_R: ui.grid = !ui.grid; break;
        case GLFW_KEY_E: ui.draw.exposure = std::clamp(ui.draw.exposure + (press.mods & GLFW_MOD_SHIFT ? -0.5f : 0.5f), -8.0f, 8.0f); break;
        case GLFW_KEY_F11: ui.toggle_fullscreen = true; break;
        case GLFW_KEY_P: screenshot = true; break;
        case GLFW_KEY_COMMA: enter_fixed(), ui.fixed_level = std::max(0, ui.fixed_level - 1), ui.highlight = true; break;
        case GLFW_KEY_PERIOD: enter_fixed(), ui.fixed_level = std::min(int(levels), ui.fixed_level + 1), ui.highlight = true; break;
        default: break;
      }
    }

    if (ui.clip != clip_before) ui.clip_changed = true;
    if (ui.clip_changed) session.crowd.frame_clip(ui.clip), ui.clip_changed = false;  // F frames the new clip
    if (ui.toggle_fullscreen) toggle_fullscreen(win, windowed), ui.toggle_fullscreen = false;
    if (ui.home) cam = home_camera(session.crowd, o.distance_a), ui.home = false;

    // Pose and LOD.
    if (!ui.paused) ui.time += dt * ui.speed;
    if (!ui.loop && ui.clip >= 0) {  // the clip's end holds
      const pm::Clip& c = model.scene().clips[std::size_t(ui.clip)];
      const float len = c.end - c.start;
      if (ui.time >= len) ui.time = std::max(0.0f, len - 1e-4f), ui.paused = true;
    }
    const auto& poses = model.container().training_poses;
    if (ui.pose_index >= 0 && ui.pose_index < int(poses.size()) && !model.domains().empty() && model.domains()[0].pm->skin >= 0) {
      const int skin = model.domains()[0].pm->skin;
      for (ViewModel* m : session.crowd.list()) {
        m->set_pose(-1, 0);
        m->set_skin_palette(skin, pm::pose_joint_matrices(m->scene(), skin, poses[std::size_t(ui.pose_index)]));
      }
      session.reference->set_pose(-1, 0);
      session.reference->set_skin_palette(skin, pm::pose_joint_matrices(model.scene(), skin, poses[std::size_t(ui.pose_index)]));
    } else {
      session.crowd.set_pose(ui.clip, ui.time);
      if (ui.clip >= 0) {
        const pm::Clip& c = model.scene().clips[std::size_t(ui.clip)];
        float len = c.end - c.start;
        session.reference->set_pose(ui.clip, c.start + (len > 0 ? std::fmod(ui.time, len) : 0.0f));
      } else {
        session.reference->set_pose(-1, 0);
      }
    }
    override_morphs(ui, &session);
    if (ui.camera >= 0 && ui.camera < int(cameras.size())) look_through(&cam, cameras[std::size_t(ui.camera)], model);
    const int w = ctx.width(), h = ctx.height();
    ImGuiIO& io = ImGui::GetIO();
    io.FontGlobalScale = std::clamp(float(h) / 720.0f, 1.0f, 2.5f);
    // 30% of the window, at least 300 px (scaled), never more than half (std::clamp needs lo <= hi).
    const int panel_w = ui.panel ? (ui.panel_collapsed ? 0 : int(std::min(std::max(0.3f * float(w), 300.0f * io.FontGlobalScale), 0.5f * float(w)))) : 0;
    const int vw = std::max(1, w - panel_w), vh = std::max(1, h);
    ui.fixed_level = std::clamp(ui.fixed_level, 0, int(levels));
    o.lod.value = std::size_t(ui.fixed_level);
    o.lod.select.viewport_height = float(vh);
    session.crowd.update_lod(o.lod, cam, dt);
    LodSettings full;
    full.mode = LodMode::kFull;
    session.reference->update_lod(full, 1.0f, 0.0f);
    r.sync();
    ref_renderer.sync();
    // The model's next collapse undoes its last applied split, in that split's domain.
    const NextCollapse collapse = ui.highlight || ui.frame_collapse ? next_collapse(model) : NextCollapse{};
    if (ui.frame_collapse)  // paused, so the animation does not carry it away
      frame_collapse(&cam, collapse, model.radius()), ui.frame_collapse = false, ui.camera = -1, ui.paused = true;
    for (std::size_t k = 0; k < model.domains().size(); ++k) {
      const bool next = ui.highlight && model.level() > 0 && model.order().domain_of(model.level() - 1) == k;
      r.set_face_values(k, next ? collapse_highlight(model.domains()[k]) : model.domains()[k].face_level);
    }

    // The 3D view: left of the panel; A/B split: the original on the left half (one model only).
    if (session.crowd.models.size() > 1) ui.split = ui.difference = false;
    DrawOptions draw = ui.draw;
    draw.highlight = ui.highlight;
    draw.time = float(now);
    if (ui.grid) draw.grid = ground_grid(session.crowd);
    draw.viewport = glm::ivec4(0, 0, vw, vh);
    if (ui.split) {
      DrawOptions left = draw;
      left.highlight = false;
      left.viewport = glm::ivec4(0, 0, vw / 2, vh);
      ref_renderer.draw(cam, left, w, h);
      draw.viewport = glm::ivec4(vw / 2, 0, vw - vw / 2, vh);
    }
    const glm::ivec4 view = draw.viewport;
    if (ui.difference) {  // the original, then the model; pixels that differ turn red
      DrawOptions plain = draw;
      plain.highlight = plain.wireframe = false;
      ref_renderer.draw(cam, plain, w, h);
      std::vector<uint8_t> a = ref_renderer.read_pixels(view.z, view.w, view.x, view.y);
      r.draw(cam, plain, w, h);
      std::vector<uint8_t> b = r.read_pixels(view.z, view.w, view.x, view.y);
      ui.difference_fraction = difference_overlay(a, &b);
      if (!diff_texture) glGenTextures(1, &diff_texture);
      glBindTexture(GL_TEXTURE_2D, diff_texture);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, view.z, view.w, 0, GL_RGBA, GL_UNSIGNED_BYTE, b.data());
    }
    ui.draw_ms = r.draw(cam, draw, w, h);
    if (ui.skeleton) r.draw_lines(cam, skeleton_lines(model), glm::vec4(0.2f, 1.0f, 0.4f, 1.0f), draw, w, h);
    ++frame;
    const bool final_shot = !o.window_shot.empty() && frame == (o.frames_given ? o.frames : 3);
    if (screenshot || final_shot) {
      std::string path = final_shot ? o.window_shot : next_screenshot_name();
      bool ok = write_png(path, view.z, view.w, r.read_pixels(view.z, view.w, view.x, view.y));
      std::printf("pmview: %s %s (%dx%d, level %zu of %zu, %zu triangles)\n", ok ? "wrote" : "cannot write", path.c_str(), view.z,
                  view.w, model.level(), levels, model.triangles());
      std::fflush(stdout);
      notice = (ok ? "screenshot " : "cannot write ") + path;
      if (final_shot) glfwSetWindowShouldClose(win, 1);
    }

    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    if (ui.difference && diff_texture)
      ImGui::GetBackgroundDrawList()->AddImage(reinterpret_cast<ImTextureID>(std::uintptr_t(diff_texture)),
                                               ImVec2(float(view.x), float(h - view.y - view.w)),
                                               ImVec2(float(view.x + view.z), float(h - view.y)), ImVec2(0, 0), ImVec2(1, 1));
    if (ui.split) {
      ImDrawList* dl = ImGui::GetBackgroundDrawList();
      dl->AddLine(ImVec2(float(vw / 2), 0), ImVec2(float(vw / 2), float(h)), IM_COL32(255, 255, 255, 160), 2.0f);
      auto label = [&](float x, const char* text) {
        ImVec2 size = ImGui::CalcTextSize(text);
        dl->AddRectFilled(ImVec2(x - 4, 4), ImVec2(x + size.x + 4, 8 + size.y), IM_COL32(0, 0, 0, 170));
        dl->AddText(ImVec2(x, 6), IM_COL32(255, 255, 255, 230), text);
      };
      label(8, "A: original (full detail)");
      label(float(vw / 2) + 8, "B: progressive mesh now");
    }
    if (builder.running()) ui.build_progress = builder.progress();
    else ui.build_progress = -1;
    if (ui.panel) {
      ui.notice = notice;
      InspectorFrame f{session.crowd, o.lod, cam, lod_distance(model, cam), w, h, panel_w, r, ref_renderer.gpu_bytes(),
                       collapse, cameras, glfwGetWindowMonitor(win) != nullptr};
      inspector(f, &ui);
      if (ui.fixed_changed) enter_fixed(), ui.fixed_changed = false;
      if (ui.lod_mode_changed >= 0) {
        if (ui.lod_mode_changed == 1) enter_fixed();
        else o.lod.mode = ui.lod_mode_changed == 0 ? LodMode::kAuto : LodMode::kFull;
        ui.lod_mode_changed = -1;
      }
    }
    ImGui::Render();
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    ctx.present();
  }
  if (diff_texture) glDeleteTextures(1, &diff_texture);
  close_window();
  return 0;
}

}  // namespace pmview
