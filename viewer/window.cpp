// The windowed viewer: GLFW (OpenGL 3.3 core) + the Dear ImGui inspector.
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "app.h"
#include "pm/poses.h"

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

struct State {
  Camera cam;
  bool drag_orbit = false, drag_dolly = false;
  double mx = 0, my = 0;
  float wheel = 0;
};

// Face values marking the next collapse: the faces it removes (2) and the faces whose corners it
// moves (3), over the colour-by-level values.
std::vector<float> collapse_highlight(const DomainView& d) {
  std::vector<float> v = d.face_level;
  std::size_t L = d.lod->level();
  if (L == 0) return v;
  const pm::ProgressiveMesh& pm = *d.pm;
  for (uint32_t c = pm.corner_offsets[L - 1]; c < pm.corner_offsets[L]; ++c) v[pm.corners[c].corner / 3] = 3.0f;
  // Faces of split L-1 are the last slots of their primitives.
  std::vector<uint32_t> live(pm.primitives.size());
  for (std::size_t p = 0; p < live.size(); ++p) live[p] = d.lod->active_faces(p);
  for (uint32_t f = pm.face_offsets[L]; f-- > pm.face_offsets[L - 1];) {
    int p = pm.primitive_of_wedge(pm.face_wedges[3 * f]);
    v[pm.primitives[std::size_t(p)].face_begin + --live[std::size_t(p)]] = 2.0f;
  }
  return v;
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
  GLFWwindow* win = glfwCreateWindow(o.width, o.height, ("pmview " + o.file).c_str(), nullptr, nullptr);
  if (!win) {
    std::fprintf(stderr, "pmview: cannot open a GL 3.3 core window; try --headless\n");
    glfwTerminate();
    return 1;
  }
  glfwMakeContextCurrent(win);
  glfwSwapInterval(1);
  GlfwContext ctx(win);
  std::string error;
  std::unique_ptr<ViewModel> model = load_model(o.file, o.geomorph_seconds, &error);
  Renderer r;
  if (!model || !r.init(ctx, &error)) {
    std::fprintf(stderr, "pmview: %s\n", error.c_str());
    glfwDestroyWindow(win);
    glfwTerminate();
    return 1;
  }
  r.upload(*model);
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui_ImplGlfw_InitForOpenGL(win, true);
  ImGui_ImplOpenGL3_Init("#version 330 core");

  State st;
  st.cam.target = model->center();
  st.cam.distance = o.distance_a * model->radius();
  glfwSetWindowUserPointer(win, &st);
  glfwSetScrollCallback(win, [](GLFWwindow* w, double, double dy) {
    ImGui_ImplGlfw_ScrollCallback(w, 0, dy);
    if (!ImGui::GetIO().WantCaptureMouse) static_cast<State*>(glfwGetWindowUserPointer(w))->wheel += float(dy);
  });

  int clip = std::max(-1, find_clip(model->scene(), o.clip));
  float t = 0, speed = 1;
  bool paused = false, step_mode = false;
  DrawOptions draw;
  draw.shading = o.shading;
  draw.wireframe = o.wireframe;
  int pose_index = -1;  // training pose shown (-1: animation)
  int fixed_level = 0;
  double last = glfwGetTime(), frame_ms = 0, draw_ms = 0;
  std::vector<float> error_plot;
  // The model's error per level (world units), every domain in one split order.
  const std::vector<float>& model_errors = model->order().errors();
  for (int k = 0; k < 200 && !model_errors.empty(); ++k) error_plot.push_back(model_errors[std::size_t(k) * model_errors.size() / 200]);
  auto key = [&](int k) { return glfwGetKey(win, k) == GLFW_PRESS; };
  bool prev[512] = {};
  auto pressed = [&](int k) {
    bool now = key(k), was = prev[k];
    prev[k] = now;
    return now && !was && !ImGui::GetIO().WantCaptureKeyboard;
  };
  while (!glfwWindowShouldClose(win)) {
    glfwPollEvents();
    double now = glfwGetTime();
    float dt = float(now - last);
    last = now;
    frame_ms = 0.9 * frame_ms + 0.1 * dt * 1000.0;
    // Camera: left drag orbits, right drag and the wheel dolly.
    double x, y;
    glfwGetCursorPos(win, &x, &y);
    bool ui = ImGui::GetIO().WantCaptureMouse;
    if (!ui && glfwGetMouseButton(win, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS) {
      st.cam.yaw -= float(x - st.mx) * 0.01f;
      st.cam.pitch = std::clamp(st.cam.pitch + float(y - st.my) * 0.01f, -1.5f, 1.5f);
    }
    if (!ui && glfwGetMouseButton(win, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS) st.cam.distance *= std::exp(float(y - st.my) * 0.01f);
    st.cam.distance *= std::exp(-0.1f * st.wheel);
    st.cam.distance = std::clamp(st.cam.distance, 0.05f * model->radius(), 1000.0f * model->radius());
    st.wheel = 0;
    st.mx = x;
    st.my = y;
    if (pressed(GLFW_KEY_ESCAPE)) glfwSetWindowShouldClose(win, 1);
    if (pressed(GLFW_KEY_SPACE)) paused = !paused;
    if (pressed(GLFW_KEY_RIGHT_BRACKET) && !model->scene().clips.empty()) clip = (clip + 1) % int(model->scene().clips.size());
    if (pressed(GLFW_KEY_LEFT_BRACKET) && !model->scene().clips.empty()) clip = clip <= 0 ? int(model->scene().clips.size()) - 1 : clip - 1;
    if (pressed(GLFW_KEY_EQUAL)) speed *= 1.25f;
    if (pressed(GLFW_KEY_MINUS)) speed /= 1.25f;
    if (pressed(GLFW_KEY_L)) o.lod.mode = o.lod.mode == LodMode::kAuto ? LodMode::kLevel : o.lod.mode == LodMode::kLevel ? LodMode::kFull : LodMode::kAuto;
    if (pressed(GLFW_KEY_G)) o.lod.geomorph = !o.lod.geomorph;
    if (pressed(GLFW_KEY_W)) draw.wireframe = !draw.wireframe;
    if (pressed(GLFW_KEY_C)) draw.shading = draw.shading == Shading::kFaceLevel ? Shading::kShaded : Shading::kFaceLevel;
    if (pressed(GLFW_KEY_COMMA)) o.lod.mode = LodMode::kLevel, fixed_level = std::max(0, fixed_level - 1), step_mode = true;
    if (pressed(GLFW_KEY_PERIOD)) o.lod.mode = LodMode::kLevel, fixed_level = std::min(int(model->max_level()), fixed_level + 1), step_mode = true;

    if (!paused) t += dt * speed;
    const auto& poses = model->container().training_poses;
    if (pose_index >= 0 && pose_index < int(poses.size()) && !model->domains().empty() && model->domains()[0].pm->skin >= 0) {
      const int skin = model->domains()[0].pm->skin;
      model->set_pose(-1, 0);
      model->set_skin_palette(skin, pm::pose_joint_matrices(model->scene(), skin, poses[std::size_t(pose_index)]));
    } else if (clip >= 0) {
      const pm::Clip& c = model->scene().clips[std::size_t(clip)];
      float len = c.end - c.start;
      model->set_pose(clip, c.start + (len > 0 ? std::fmod(t, len) : 0));
    } else {
      model->set_pose(-1, 0);
    }
    o.lod.value = std::size_t(fixed_level);
    int w = ctx.width(), h = ctx.height();
    o.lod.select.viewport_height = float(h);
    model->update_lod(o.lod, lod_distance(*model, st.cam), dt);
    r.sync(*model);
    // The next collapse of the model is in the domain of its last applied split.
    for (std::size_t i = 0; i < model->domains().size(); ++i) {
      const bool next = model->level() > 0 && model->order().domain_of(model->level() - 1) == i;
      r.set_face_values(i, step_mode && next ? collapse_highlight(model->domains()[i]) : model->domains()[i].face_level);
    }
    draw_ms = r.draw(*model, st.cam, draw, w, h);

    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    ImGui::Begin("skelpm inspector");
    ImGui::Text("triangles %zu / %zu", model->triangles(), model->full_triangles());
    ImGui::Text("frame %.2f ms  draw %.3f ms (GPU)", frame_ms, draw_ms);
    if (!model->domains().empty()) {
      const int max_level = int(model->max_level());
      ImGui::Text("level %zu / %d  distance %.3f", model->level(), max_level, st.cam.distance);
      int mode = int(o.lod.mode == LodMode::kAuto ? 0 : o.lod.mode == LodMode::kLevel ? 1 : 2);
      if (ImGui::Combo("LOD", &mode, "auto\0fixed level\0full\0"))
        o.lod.mode = mode == 0 ? LodMode::kAuto : mode == 1 ? LodMode::kLevel : LodMode::kFull;
      if (ImGui::SliderInt("level", &fixed_level, 0, max_level)) o.lod.mode = LodMode::kLevel;
      if (ImGui::Button("< collapse")) fixed_level = std::max(0, fixed_level - 1), o.lod.mode = LodMode::kLevel, step_mode = true;
      ImGui::SameLine();
      if (ImGui::Button("split >")) fixed_level = std::min(max_level, fixed_level + 1), o.lod.mode = LodMode::kLevel, step_mode = true;
      ImGui::SameLine();
      ImGui::Checkbox("highlight next collapse", &step_mode);
      ImGui::SliderFloat("tau (px)", &o.lod.select.tau_px, 0.1f, 20.0f, "%.2f", ImGuiSliderFlags_Logarithmic);
      ImGui::Checkbox("geomorph", &o.lod.geomorph);
      ImGui::PlotLines("error per level", error_plot.data(), int(error_plot.size()), 0, nullptr, 0.0f, FLT_MAX, ImVec2(0, 60));
    }
    ImGui::Checkbox("wireframe", &draw.wireframe);
    int shading = int(draw.shading);
    if (ImGui::Combo("colour", &shading, "shaded\0facets\0silhouette\0vanishing level\0joint weight\0")) draw.shading = Shading(shading);
    if (draw.shading == Shading::kHeat) {
      int joints = model->scene().skins.empty() ? 1 : int(model->scene().skins[0].joints.size());
      ImGui::SliderInt("joint", &draw.heat_joint, 0, std::max(0, joints - 1));
    }
    if (!model->scene().clips.empty()) {
      ImGui::SliderInt("clip", &clip, -1, int(model->scene().clips.size()) - 1, clip >= 0 ? model->scene().clips[std::size_t(clip)].name.c_str() : "rest");
      ImGui::Checkbox("pause", &paused);
      ImGui::SameLine();
      ImGui::SliderFloat("speed", &speed, 0.0f, 4.0f);
      if (clip >= 0) {
        const pm::Clip& c = model->scene().clips[std::size_t(clip)];
        float len = std::max(1e-3f, c.end - c.start), ph = std::fmod(t, len);
        if (ImGui::SliderFloat("time", &ph, 0.0f, len)) t = ph, paused = true;
      }
    }
    ImGui::SliderInt("training pose", &pose_index, -1, int(poses.size()) - 1, pose_index >= 0 ? "pose %d" : "animation");
    ImGui::TextWrapped("%s", usage().substr(usage().find("Window controls")).c_str());
    ImGui::End();
    ImGui::Render();
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    ctx.present();
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(win);
  glfwTerminate();
  return 0;
}

}  // namespace pmview
