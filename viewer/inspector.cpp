#include "inspector.h"

#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>

namespace pmview {
namespace {

constexpr Shading kShadings[] = {Shading::kMaterial, Shading::kShaded, Shading::kFacets, Shading::kFaceLevel, Shading::kHeat,
                                 Shading::kSilhouette};
constexpr const char* kShadingNames = "material\0shaded\0facets\0vanishing level\0joint weight\0silhouette\0";

// Omitted error against level on a log scale, with axes, the pixel budget and the current level.
void error_plot(const std::vector<float>& errors, std::size_t level, float distance, const pm::SelectOptions& sel) {
  const std::size_t n = errors.size();
  if (n == 0) return;
  float lo = INFINITY, hi = 0;
  for (float e : errors)
    if (e > 0) lo = std::min(lo, e), hi = std::max(hi, e);
  if (!(hi > 0)) return;
  if (!(hi > lo)) lo = hi * 0.1f;
  const float llo = std::log10(lo), lhi = std::log10(hi);
  ImDrawList* dl = ImGui::GetWindowDrawList();
  const float margin = ImGui::CalcTextSize("1e-00").x + 6, th = ImGui::GetTextLineHeight();
  ImVec2 p0 = ImGui::GetCursorScreenPos();
  const float W = ImGui::GetContentRegionAvail().x, H = 9 * th;
  ImVec2 a(p0.x + margin, p0.y + 2), b(p0.x + W - 4, p0.y + H - th - 4);  // plot box
  dl->AddRectFilled(a, b, IM_COL32(25, 25, 30, 255));
  dl->AddRect(a, b, IM_COL32(140, 140, 150, 255));
  auto px = [&](double l) { return a.x + float(l / double(n)) * (b.x - a.x); };
  auto py = [&](float e) { return b.y - (std::log10(std::max(e, lo)) - llo) / (lhi - llo) * (b.y - a.y); };
  for (int d = int(std::ceil(llo)); d <= int(std::floor(lhi)); ++d) {  // decades
    float y = py(std::pow(10.0f, float(d)));
    dl->AddLine(ImVec2(a.x, y), ImVec2(b.x, y), IM_COL32(70, 70, 80, 255));
    char t[16];
    std::snprintf(t, sizeof t, "1e%d", d);
    dl->AddText(ImVec2(p0.x, y - 0.5f * th), IM_COL32(180, 180, 190, 255), t);
  }
  const int samples = std::max(2, int(b.x - a.x));
  ImVec2 prev;
  for (int i = 0; i < samples; ++i) {
    std::size_t l = std::size_t(double(i) / double(samples - 1) * double(n - 1));
    ImVec2 q(px(double(l)), py(errors[l]));
    if (i) dl->AddLine(prev, q, IM_COL32(90, 200, 255, 255), 1.5f);
    prev = q;
  }
  // The error that projects to tau pixels at the current distance, and the current level.
  const float tau_err = sel.tau_px / std::max(1e-12f, pm::projected_error(1.0f, distance, sel));
  if (tau_err > lo && tau_err < hi) dl->AddLine(ImVec2(a.x, py(tau_err)), ImVec2(b.x, py(tau_err)), IM_COL32(120, 255, 120, 200));
  dl->AddLine(ImVec2(px(double(level)), a.y), ImVec2(px(double(level)), b.y), IM_COL32(255, 220, 60, 255), 2.0f);
  dl->AddText(ImVec2(a.x, b.y + 2), IM_COL32(180, 180, 190, 255), "0");
  char t[64];
  std::snprintf(t, sizeof t, "level %zu", n);
  dl->AddText(ImVec2(b.x - ImGui::CalcTextSize(t).x, b.y + 2), IM_COL32(180, 180, 190, 255), t);
  ImGui::InvisibleButton("error plot", ImVec2(W, H));
  if (ImGui::IsItemHovered()) {
    float mx = ImGui::GetIO().MousePos.x;
    std::size_t l = std::size_t(std::clamp((mx - a.x) / (b.x - a.x), 0.0f, 1.0f) * float(n));
    float e = l < n ? errors[l] : 0.0f;
    ImGui::SetTooltip("level %zu: omitted error %.3g (model units) = %.2f px now", l, e, pm::projected_error(e, distance, sel));
  }
  ImGui::PushStyleColor(ImGuiCol_Text, ImGui::GetStyleColorVec4(ImGuiCol_TextDisabled));
  ImGui::TextWrapped("blue: error omitted per level (log scale); yellow: the level now; green: the error tau allows here");
  ImGui::PopStyleColor();
}


std::string node_name(const pm::Scene& scene, int n) {
  const std::string& name = scene.nodes[std::size_t(n)].name;
  return name.empty() ? "node " + std::to_string(n) : name;
}

}  // namespace

void stream_lines(const StreamPanel& s) {
  const double pct = s.total ? 100.0 * double(s.bytes) / double(s.total) : 0.0;
  if (s.total)
    ImGui::Text("stream: %llu / %llu bytes (%.1f%%)", static_cast<unsigned long long>(s.bytes),
                static_cast<unsigned long long>(s.total), pct);
  else
    ImGui::Text("stream: %llu bytes", static_cast<unsigned long long>(s.bytes));
  if (s.max_level || s.level) ImGui::Text("model level %zu / %zu arrived", s.level, s.max_level);
  if (s.first_s >= 0)
    ImGui::Text("first frame after %.2f s, %llu bytes (%.1f%%)", s.first_s, static_cast<unsigned long long>(s.first_bytes),
                s.total ? 100.0 * double(s.first_bytes) / double(s.total) : 0.0);
  else
    ImGui::Text("waiting for the first level (%.1f s)", s.elapsed_s);
  if (!s.message.empty()) {
    ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(1.0f, 0.45f, 0.35f, 1.0f));
    ImGui::TextWrapped("%s%s", s.message.c_str(), s.first_s >= 0 ? " (the last level stays)" : "");
    ImGui::PopStyleColor();
  } else if (s.ended) {
    ImGui::TextUnformatted(s.whole ? "stream complete: the whole file" : "stream complete");
  }
  if (!s.note.empty()) ImGui::TextWrapped("%s", s.note.c_str());
}

namespace {

void stats(const InspectorFrame& f, const InspectorState& s) {
  const ViewModel& model = *f.crowd.models[0];
  if (s.stream.on) stream_lines(s.stream);
  const float fps = s.frame_ms > 0 ? float(1000.0 / s.frame_ms) : 0.0f;
  ImGui::Text("%.0f fps (%.2f ms), draw %.3f ms GPU", fps, s.frame_ms, s.draw_ms);
  std::size_t vertices = 0;
  for (const auto& m : f.crowd.models) vertices += m->vertices();
  ImGui::Text("triangles %zu / %zu%s", f.crowd.triangles(), f.crowd.models.size() * model.full_triangles(),
              f.crowd.models.size() > 1 ? " (crowd)" : "");
  ImGui::Text("vertices %zu, draw calls %zu", vertices, f.renderer.last_draw().draw_calls);
  ImGui::Text("GPU memory %.1f MB (+ %.1f MB the A/B original)", double(f.renderer.gpu_bytes()) / 1e6,
              double(f.reference_gpu_bytes) / 1e6);
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("buffers and textures this viewer made: vertex and index buffers, face values, the materials' textures "
                      "(with mips) and the environment; the driver's own use is not counted");
}

// The next collapse: where (domain, split), what (wedges), how much it costs.
void collapse_info(const InspectorFrame& f, InspectorState* s) {
  const NextCollapse& c = f.collapse;
  if (!c.any) {
    ImGui::TextDisabled("level 0: no collapse left");
    return;
  }
  auto list = [](const std::vector<uint32_t>& w) {
    std::string out;
    for (std::size_t i = 0; i < w.size() && i < 6; ++i) out += (i ? " " : "") + std::to_string(w[i]);
    return w.size() > 6 ? out + " .. (" + std::to_string(w.size()) + ")" : out;
  };
  ImGui::Text("next collapse: domain %zu, split %zu", c.domain, c.split);
  ImGui::TextWrapped("wedges %s merge into %s; %zu faces go, %zu corners move", list(c.fine).c_str(), list(c.coarse).c_str(),
                     c.faces_removed, c.corners_moved);
  if (c.cost >= 0)
    ImGui::Text("error %.3g (%.2f px now), cost %.3g", c.error, pm::projected_error(c.error, f.lod_distance, f.lod.select), c.cost);
  else
    ImGui::Text("error %.3g (%.2f px now), no cost in the file", c.error, pm::projected_error(c.error, f.lod_distance, f.lod.select));
  if (ImGui::Button("frame it (Z)")) s->frame_collapse = true;
}

void lighting(InspectorState* s) {
  ImGui::SliderFloat("exposure", &s->draw.exposure, -4.0f, 4.0f, "%+.1f EV");
  int tone = int(s->draw.tone_map);
  if (ImGui::Combo("tone map", &tone, "Khronos PBR Neutral\0ACES\0none (clamp)\0")) s->draw.tone_map = ToneMap(tone);
  float degrees = s->draw.environment_yaw * 57.29578f;
  if (ImGui::SliderFloat("sun", &degrees, -180.0f, 180.0f, "%.0f deg")) s->draw.environment_yaw = degrees / 57.29578f;
  ImGui::Checkbox("ground grid", &s->grid);
}

void view(const InspectorFrame& f, InspectorState* s) {
  if (!f.cameras.empty()) {
    const char* now = s->camera >= 0 ? f.cameras[std::size_t(s->camera)].name.c_str() : "orbit";
    if (ImGui::BeginCombo("camera", now)) {
      if (ImGui::Selectable("orbit", s->camera < 0)) s->camera = -1, s->home = true;
      for (int i = 0; i < int(f.cameras.size()); ++i)
        if (ImGui::Selectable((f.cameras[std::size_t(i)].name + "##" + std::to_string(i)).c_str(), s->camera == i)) s->camera = i;
      ImGui::EndCombo();
    }
  }
  int mouse = int(s->mouse);
  if (ImGui::Combo("mouse", &mouse, "skelpm (right drag dolly)\0three.js (right drag pan)\0")) s->mouse = MouseScheme(mouse);
  if (ImGui::Button("home view")) s->home = true;
  ImGui::SameLine();
  if (ImGui::Button(f.fullscreen ? "leave full screen" : "full screen")) s->toggle_fullscreen = true;
}

// Clips: a drop-down, play / pause, loop, speed and the time.
void animation(const InspectorFrame& f, InspectorState* s) {
  const ViewModel& model = *f.crowd.models[0];
  const pm::Scene& scene = model.scene();
  if (!scene.clips.empty()) {
    auto clip_name = [&](int i) {
      if (i < 0) return std::string("rest pose");
      const pm::Clip& c = scene.clips[std::size_t(i)];
      char len[32];
      std::snprintf(len, sizeof len, " (%.2f s)", double(c.end - c.start));
      return (c.name.empty() ? "clip " + std::to_string(i) : c.name) + len;
    };
    if (ImGui::BeginCombo("clip", clip_name(s->clip).c_str())) {
      for (int i = -1; i < int(scene.clips.size()); ++i)
        if (ImGui::Selectable((clip_name(i) + "##" + std::to_string(i)).c_str(), s->clip == i)) {
          s->clip = i, s->time = 0, s->clip_changed = true;
        }
      ImGui::EndCombo();
    }
    if (ImGui::Button(s->paused ? "play" : "pause")) {
      s->paused = !s->paused;
      if (!s->paused && s->clip >= 0 && !s->loop) {  // play at the end starts over
        const pm::Clip& c = scene.clips[std::size_t(s->clip)];
        if (s->time >= c.end - c.start - 1e-3f) s->time = 0;
      }
    }
    ImGui::SameLine();
    ImGui::Checkbox("loop", &s->loop);
    ImGui::SameLine();
    ImGui::SliderFloat("speed", &s->speed, 0.0f, 4.0f);
    if (s->clip >= 0) {
      const pm::Clip& c = scene.clips[std::size_t(s->clip)];
      float len = std::max(1e-3f, c.end - c.start), ph = std::fmod(s->time, len);
      if (!s->loop) ph = std::min(s->time, len);
      if (ImGui::SliderFloat("time", &ph, 0.0f, len, "%.2f s")) s->time = ph, s->paused = true;
    }
  }
  const int poses = int(model.container().training_poses.size());
  if (poses > 0) ImGui::SliderInt("training pose", &s->pose_index, -1, poses - 1, s->pose_index >= 0 ? "pose %d" : "animation");
}

// A slider per morph target of every node with weights; moving one overrides the animation's
// weights of that node until its "animation" box is ticked again.
void morph_targets(const InspectorFrame& f, InspectorState* s) {
  const ViewModel& model = *f.crowd.models[0];
  const pm::Scene& scene = model.scene();
  for (int n = 0; n < int(scene.nodes.size()); ++n) {
    auto found = s->morph_override.find(n);
    const std::vector<float>& now = found != s->morph_override.end() ? found->second : model.morph_weights(n);
    if (now.empty()) continue;
    ImGui::PushID(n);
    ImGui::TextUnformatted(node_name(scene, n).c_str());
    bool animated = found == s->morph_override.end();
    ImGui::SameLine();
    if (ImGui::Checkbox("animation", &animated)) {
      if (animated) s->morph_override.erase(n);
      else s->morph_override[n] = model.morph_weights(n);
    }
    std::vector<float> w = now;
    bool moved = false;
    for (std::size_t k = 0; k < w.size(); ++k) moved |= ImGui::SliderFloat(("target " + std::to_string(k)).c_str(), &w[k], 0.0f, 1.0f);
    if (moved) s->morph_override[n] = w;
    ImGui::PopID();
  }
}

// The node hierarchy; a node that draws a progressive mesh shows its domains' levels.
void node_tree(const ViewModel& model, int n, const std::vector<std::vector<std::size_t>>& domains_of) {
  const pm::Scene& scene = model.scene();
  const pm::Node& node = scene.nodes[std::size_t(n)];
  std::string label = node_name(scene, n);
  if (node.mesh >= 0) label += "  [mesh " + std::to_string(node.mesh) + (node.skin >= 0 ? ", skinned" : "") + "]";
  const bool leaf = node.children.empty() && domains_of[std::size_t(n)].empty();
  ImGuiTreeNodeFlags flags = leaf ? ImGuiTreeNodeFlags_Leaf | ImGuiTreeNodeFlags_NoTreePushOnOpen : 0;
  const bool open = ImGui::TreeNodeEx((void*)(std::intptr_t)n, flags, "%s", label.c_str());
  if (leaf || !open) return;
  for (std::size_t k : domains_of[std::size_t(n)]) {
    const DomainView& d = model.domains()[k];
    ImGui::BulletText("domain %zu: level %zu / %zu, %zu triangles", k, d.lod->level(), d.pm->vsplit_count(), d.lod->triangle_count());
  }
  for (int c : node.children) node_tree(model, c, domains_of);
  ImGui::TreePop();
}

void nodes(const ViewModel& model) {
  const pm::Scene& scene = model.scene();
  std::vector<std::vector<std::size_t>> domains_of(scene.nodes.size());
  for (std::size_t k = 0; k < model.domains().size(); ++k)
    for (int sp : model.domains()[k].scene_primitive) {
      const int node = sp >= 0 ? scene.primitives[std::size_t(sp)].node : -1;
      auto& list = node >= 0 ? domains_of[std::size_t(node)] : domains_of[0];
      if (node >= 0 && std::find(list.begin(), list.end(), k) == list.end()) list.push_back(k);
    }
  for (int r : scene.roots) node_tree(model, r, domains_of);
}

}  // namespace

Shading next_shading(Shading s) {
  const int n = int(sizeof kShadings / sizeof kShadings[0]);
  for (int i = 0; i < n; ++i)
    if (kShadings[i] == s) return kShadings[(i + 1) % n];
  return kShadings[0];
}

void inspector(const InspectorFrame& f, InspectorState* s) {
  ViewModel& model = *f.crowd.models[0];
  const float pw = float(std::max(f.panel_width, 1));
  ImGui::SetNextWindowPos(ImVec2(float(f.width) - (s->panel_collapsed ? 0.0f : pw), 0), ImGuiCond_Always,
                          ImVec2(s->panel_collapsed ? 1.0f : 0.0f, 0));
  if (!s->panel_collapsed) ImGui::SetNextWindowSize(ImVec2(pw, float(f.height)), ImGuiCond_Always);
  ImGui::SetNextWindowCollapsed(s->panel_collapsed, ImGuiCond_Always);
  bool open = ImGui::Begin("skelpm inspector", nullptr, ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize);
  s->panel_collapsed = ImGui::IsWindowCollapsed();
  if (!open) {
    ImGui::End();
    return;
  }
  ImGui::PushAllowKeyboardFocus(false);  // Tab never moves focus into a field (hotkeys stay live)
  ImGui::PushItemWidth(-ImGui::CalcTextSize("highlight next ").x);  // room for the labels
  if (!s->notice.empty()) {
    ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(1.0f, 0.85f, 0.3f, 1.0f));
    ImGui::TextWrapped("%s", s->notice.c_str());
    ImGui::PopStyleColor();
    ImGui::Separator();
  }
  if (s->build_progress >= 0) {
    ImGui::ProgressBar(s->build_progress, ImVec2(-1, 0), "building the progressive mesh");
  }
  stats(f, *s);
  if (f.crowd.models.size() > 1) ImGui::TextWrapped("%zu instances; below, the first (a corner of the grid)", f.crowd.models.size());
  // Per domain: level, triangles and the projected error now (a list that scrolls past 4).
  const std::size_t nd = model.domains().size();
  if (nd > 0 && (nd <= 4 || ImGui::TreeNode("domains", "%zu domains", nd))) {
    if (nd > 4) ImGui::BeginChild("domain list", ImVec2(0, 5 * ImGui::GetTextLineHeightWithSpacing()));
    for (std::size_t k = 0; k < nd; ++k) {
      const DomainView& d = model.domains()[k];
      std::size_t L = d.lod->level(), N = d.pm->vsplit_count();
      float err = L < N ? d.pm->errors[L] : 0.0f;
      ImGui::Text("domain %zu: level %zu / %zu, %zu tris, %.2f px", k, L, N, d.lod->triangle_count(),
                  pm::projected_error(err, f.lod_distance, f.lod.select));
    }
    if (nd > 4) ImGui::EndChild(), ImGui::TreePop();
  }
  if (model.domains().empty()) ImGui::TextDisabled("no progressive mesh: drawn at full detail");
  ImGui::Text("distance %.2f radii", f.camera.distance / f.crowd.radius);
  ImGui::Separator();
  if (!model.domains().empty()) {
    const int N = int(model.max_level()), now = int(model.level());
    int mode = f.lod.mode == LodMode::kLevel ? 1 : f.lod.mode == LodMode::kFull ? 2 : 0;
    if (ImGui::Combo("LOD", &mode, "auto (tau)\0fixed level\0full\0")) s->lod_mode_changed = mode;
    // The slider shows the level drawn now in every mode; moving it fixes the level there.
    int shown = f.lod.mode == LodMode::kLevel ? s->fixed_level : now;
    if (ImGui::SliderInt("level", &shown, 0, N)) s->fixed_level = shown, s->fixed_changed = true;
    if (ImGui::Button("< collapse")) s->fixed_changed = true, s->fixed_level = std::max(0, (f.lod.mode == LodMode::kLevel ? s->fixed_level : now) - 1), s->highlight = true;
    ImGui::SameLine();
    if (ImGui::Button("split >")) s->fixed_changed = true, s->fixed_level = std::min(N, (f.lod.mode == LodMode::kLevel ? s->fixed_level : now) + 1), s->highlight = true;
    ImGui::SameLine();
    ImGui::Checkbox("highlight next", &s->highlight);
    if (s->highlight) {
      ImGui::TextColored(ImVec4(1, 0, 1, 1), "magenta");
      ImGui::SameLine();
      ImGui::TextWrapped("faces the next collapse removes;");
      ImGui::TextColored(ImVec4(0, 1, 1, 1), "cyan");
      ImGui::SameLine();
      ImGui::TextWrapped("faces whose corners it moves");
      collapse_info(f, s);
    }
    ImGui::SliderFloat("tau (px)", &f.lod.select.tau_px, 0.1f, 20.0f, "%.2f", ImGuiSliderFlags_Logarithmic);
    ImGui::Checkbox("geomorph", &f.lod.geomorph);
    error_plot(model.level_errors(), model.level(), f.lod_distance, f.lod.select);
  }
  ImGui::Separator();
  int shading = 0;
  for (int i = 0; i < int(sizeof kShadings / sizeof kShadings[0]); ++i)
    if (kShadings[i] == s->draw.shading) shading = i;
  if (ImGui::Combo("colour", &shading, kShadingNames)) s->draw.shading = kShadings[shading];
  if (s->draw.shading == Shading::kFaceLevel) ImGui::TextWrapped("grey: base mesh; blue to red: the split that adds the face, first to last");
  if (s->draw.shading == Shading::kHeat && !model.scene().skins.empty()) {
    const pm::Skin& skin = model.scene().skins[0];
    s->draw.heat_joint = std::clamp(s->draw.heat_joint, 0, int(skin.joints.size()) - 1);
    auto name = [&](int j) {
      const std::string& n = model.scene().nodes[std::size_t(skin.joints[std::size_t(j)])].name;
      return n.empty() ? "joint " + std::to_string(j) : n;
    };
    ImGui::TextWrapped("the joint's skin weight: blue 0, green 0.5, red 1");
    if (ImGui::BeginCombo("joint", name(s->draw.heat_joint).c_str())) {
      for (int j = 0; j < int(skin.joints.size()); ++j)
        if (ImGui::Selectable(name(j).c_str(), j == s->draw.heat_joint)) s->draw.heat_joint = j;
      ImGui::EndCombo();
    }
  }
  ImGui::Checkbox("wireframe", &s->draw.wireframe);
  ImGui::SameLine();
  ImGui::Checkbox("skeleton", &s->skeleton);
  if (f.crowd.models.size() == 1) {  // A/B against the original: one model only
    ImGui::Checkbox("A/B split", &s->split);
    ImGui::SameLine();
    ImGui::Checkbox("difference", &s->difference);
    if (s->difference)  // three significant digits: a fine level differs in a few pixels, not in "0.00%"
      ImGui::TextWrapped("%.3g%% of the view's pixels differ from the original", 100.0 * s->difference_fraction);
  } else {
    s->split = s->difference = false;
  }
  if (ImGui::CollapsingHeader("lighting", ImGuiTreeNodeFlags_DefaultOpen)) lighting(s);
  if (ImGui::CollapsingHeader("view", ImGuiTreeNodeFlags_DefaultOpen)) view(f, s);
  if (ImGui::CollapsingHeader("animation", ImGuiTreeNodeFlags_DefaultOpen)) animation(f, s);
  bool any_morph = false;
  for (int n = 0; n < int(model.scene().nodes.size()) && !any_morph; ++n) any_morph = !model.morph_weights(n).empty();
  if (any_morph && ImGui::CollapsingHeader("morph targets")) morph_targets(f, s);
  if (ImGui::CollapsingHeader("nodes")) nodes(model);
  ImGui::PopItemWidth();
  if (ImGui::CollapsingHeader("keys")) ImGui::TextWrapped("%s", usage().substr(usage().find("Window controls")).c_str());
  ImGui::PopAllowKeyboardFocus();
  ImGui::End();
}

}  // namespace pmview
