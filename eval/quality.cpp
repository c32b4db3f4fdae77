#include "eval/quality.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <random>
#include <thread>
#include <tuple>

#include "eval/baselines.h"
#include "pm/lod_state.h"
#include "pm/skeleton.h"

namespace pm::eval {
namespace {

// Uniform double in [0, 1) from two 32-bit draws (the same mapping as metric.cpp's sampler).
double uniform01(std::mt19937& rng) {
  const uint64_t a = rng() >> 5;
  const uint64_t b = rng() >> 6;
  return double((a << 26) | b) * (1.0 / 9007199254740992.0);
}

// Nodes whose motion moves the skin: its joints and their ancestors.
std::vector<char> skin_drivers(const Scene& scene, int skin) {
  std::vector<char> drives(scene.nodes.size(), 0);
  if (skin < 0 || std::size_t(skin) >= scene.skins.size()) return drives;
  for (int j : scene.skins[std::size_t(skin)].joints)
    for (int v = j; v >= 0 && std::size_t(v) < scene.nodes.size() && !drives[std::size_t(v)];
         v = scene.nodes[std::size_t(v)].parent)
      drives[std::size_t(v)] = 1;
  return drives;
}

std::string frame_label(const Scene& scene, int clip, float time) {
  const Clip& c = scene.clips[std::size_t(clip)];
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "@%.4g", double(time));
  return (c.name.empty() ? "clip" + std::to_string(clip) : c.name) + buffer;
}

double elapsed_ms(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace

std::vector<int> animated_clips(const Scene& scene, int skin) {
  std::vector<int> out;
  const std::vector<char> drives = skin_drivers(scene, skin);
  for (std::size_t c = 0; c < scene.clips.size(); ++c) {
    const Clip& clip = scene.clips[c];
    if (!(clip.end > clip.start)) continue;  // one instant: the builder trains on it
    const bool moves = std::any_of(clip.channels.begin(), clip.channels.end(), [&](const Channel& ch) {
      return ch.node >= 0 && std::size_t(ch.node) < drives.size() && drives[std::size_t(ch.node)];
    }) || std::any_of(clip.weight_channels.begin(), clip.weight_channels.end(), [&](const Channel& ch) {
      return std::any_of(scene.primitives.begin(), scene.primitives.end(),
                         [&](const Primitive& p) { return p.skin == skin && p.node == ch.node; });
    });
    if (moves) out.push_back(int(c));
  }
  return out;
}

std::vector<ClipTime> training_frames(const std::vector<PoseSpec>& poses) {
  std::vector<ClipTime> out;
  for (const PoseSpec& p : poses)
    if (p.kind == PoseSpec::Kind::kFrame) out.push_back({p.clip, p.time});
  return out;
}

std::vector<EvalPose> held_out_frames(const Scene& scene, int skin, int per_clip, double offset,
                                      const std::vector<ClipTime>& exclude) {
  std::vector<EvalPose> out;
  if (skin < 0 || std::size_t(skin) >= scene.skins.size() || per_clip <= 0) return out;
  for (int c : animated_clips(scene, skin)) {
    const Clip& clip = scene.clips[std::size_t(c)];
    const double length = double(clip.end) - double(clip.start);
    for (int i = 0; i < per_clip; ++i) {
      const float t = float(double(clip.start) + (double(i) + offset) * length / double(per_clip));
      const bool trained = std::any_of(exclude.begin(), exclude.end(), [&](const ClipTime& e) {
        return e.clip == c && std::abs(double(e.time) - double(t)) <= 1e-5 * length;
      });
      if (trained) continue;
      EvalPose p;
      p.label = frame_label(scene, c, t);
      p.clip = c;
      p.time = t;
      p.globals = global_transforms(scene, sample_clip(scene, c, t));
      p.joints = joint_matrices(scene, skin, p.globals);
      PoseSpec frame;
      frame.kind = PoseSpec::Kind::kFrame;
      frame.clip = c;
      frame.time = t;
      p.morph = morph_weights(scene, frame);
      out.push_back(std::move(p));
    }
  }
  return out;
}

std::vector<EvalPose> random_poses(const Scene& scene, int skin, int count, float max_degrees, uint32_t seed) {
  std::vector<EvalPose> out;
  if (skin < 0 || std::size_t(skin) >= scene.skins.size()) return out;
  const Skin& s = scene.skins[std::size_t(skin)];
  // Each joint node once, even if a skin lists it twice.
  std::vector<int> nodes;
  for (int j : s.joints)
    if (j >= 0 && std::size_t(j) < scene.nodes.size() && std::find(nodes.begin(), nodes.end(), j) == nodes.end())
      nodes.push_back(j);
  std::mt19937 rng(seed);
  const double max_radians = double(max_degrees) * std::numbers::pi / 180.0;
  for (int k = 0; k < count; ++k) {
    Scene skeleton;  // nodes only: a matrix node gets the rotation in its matrix
    skeleton.nodes = scene.nodes;
    LocalPose local = rest_pose(scene);
    for (int n : nodes) {
      const double z = 2.0 * uniform01(rng) - 1.0, phi = 2.0 * std::numbers::pi * uniform01(rng);
      const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
      const glm::vec3 axis(float(r * std::cos(phi)), float(r * std::sin(phi)), float(z));
      const float angle = float(uniform01(rng) * max_radians);
      const glm::quat turn = glm::angleAxis(angle, axis);
      Node& node = skeleton.nodes[std::size_t(n)];
      if (node.has_matrix)
        node.matrix = node.matrix * glm::mat4_cast(turn);
      else
        local.rotation[std::size_t(n)] = local.rotation[std::size_t(n)] * turn;
    }
    EvalPose p;
    p.label = "random#" + std::to_string(k);
    p.globals = global_transforms(skeleton, local);
    p.joints = joint_matrices(scene, skin, p.globals);
    p.morph = morph_weights(scene, PoseSpec{});  // the default weights
    out.push_back(std::move(p));
  }
  return out;
}

EvalPose bind_pose(const Scene& scene, int skin) {
  EvalPose p;
  p.label = "bind";
  p.morph = morph_weights(scene, PoseSpec{});
  if (skin >= 0 && std::size_t(skin) < scene.skins.size())
    p.joints.assign(scene.skins[std::size_t(skin)].joints.size(), glm::mat4(1.0f));
  return p;
}

ErrorSummary summarize(std::vector<SurfaceError> per_pose) {
  ErrorSummary s;
  s.per_pose = std::move(per_pose);
  if (s.per_pose.empty()) return s;
  for (const SurfaceError& e : s.per_pose) {
    s.mean_eq3 += e.eq3;
    s.mean_rms += e.rms;
    s.mean_hausdorff += e.hausdorff;
    s.max_eq3 = std::max(s.max_eq3, e.eq3);
    s.max_rms = std::max(s.max_rms, e.rms);
    s.max_hausdorff = std::max(s.max_hausdorff, e.hausdorff);
  }
  const double n = double(s.per_pose.size());
  s.mean_eq3 /= n;
  s.mean_rms /= n;
  s.mean_hausdorff /= n;
  return s;
}

ErrorSummary pose_error(const SkinnedMesh& original, const SkinnedMesh& simplified, const std::vector<EvalPose>& poses,
                        int samples, int threads) {
  return pose_error(original, simplified, poses, {}, samples, threads);
}

ErrorSummary pose_error(const SkinnedMesh& original, const SkinnedMesh& simplified, const std::vector<EvalPose>& poses,
                        const std::vector<std::vector<glm::mat4>>& simplified_joints, int samples, int threads) {
  std::vector<SurfaceError> per_pose(poses.size());
  std::size_t workers = threads > 0 ? std::size_t(threads) : std::max(1u, std::thread::hardware_concurrency());
  workers = std::min(workers, poses.size());
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t i; (i = next.fetch_add(1)) < poses.size();)
      per_pose[i] = surface_error(
          pose(original, poses[i].joints, poses[i].morph),
          pose(simplified, i < simplified_joints.size() ? simplified_joints[i] : poses[i].joints, poses[i].morph), samples);
  };
  if (workers <= 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    for (std::size_t t = 0; t < workers; ++t) pool.emplace_back(work);
    for (std::thread& t : pool) t.join();
  }
  return summarize(std::move(per_pose));
}

const std::vector<Method>& all_methods() {
  static const std::vector<Method> methods = {Method::kSkelpm, Method::kSkelpmBindOnly, Method::kSkelpmBarycentric,
                                              Method::kSkelpmPrinted, Method::kSkelpmPaper, Method::kMeshopt, Method::kMeshoptIndexed,
                                              Method::kOpenMesh};
  return methods;
}

const char* method_name(Method method) {
  switch (method) {
    case Method::kSkelpm: return "skelpm";
    case Method::kSkelpmBindOnly: return "bind-only";
    case Method::kSkelpmBarycentric: return "corrected-eq2";
    case Method::kSkelpmPrinted: return "printed-eq2";
    case Method::kSkelpmPaper: return "paper-placement";
    case Method::kMeshopt: return "meshopt";
    case Method::kMeshoptIndexed: return "meshopt-indexed";
    case Method::kOpenMesh: return "openmesh";
  }
  return "?";
}

bool is_skelpm(Method method) {
  return method != Method::kMeshopt && method != Method::kMeshoptIndexed && method != Method::kOpenMesh;
}

BuildOptions method_options(Method method) {
  BuildOptions o;
  switch (method) {
    case Method::kSkelpmBindOnly:
      o.poses.bind = true;
      o.poses.frames_per_clip = 0;
      o.poses.extremes = 0;
      o.poses.morphs = false;
      break;
    case Method::kSkelpmBarycentric: o.weights = WeightRule::kBarycentric; break;
    case Method::kSkelpmPrinted: o.weights = WeightRule::kPrinted; break;
    case Method::kSkelpmPaper: o.placement = Placement::kPerPose; break;
    default: break;
  }
  return o;
}

int main_skin(const Scene& scene) {
  std::map<int, std::size_t> triangles;
  for (const Primitive& p : scene.primitives)
    if (p.skin >= 0) triangles[p.skin] += p.indices.size() / 3;
  int best = -1;
  std::size_t most = 0;
  for (const auto& [skin, count] : triangles)
    if (best < 0 || count > most) best = skin, most = count;
  return best;
}

std::size_t level_for_fraction(const ProgressiveMesh& pm, double fraction) {
  const double target = fraction * double(pm.face_count());
  const std::size_t base = pm.base_face_count();
  for (std::size_t k = 0; k <= pm.vsplit_count(); ++k)
    if (double(base + pm.face_offsets[k]) >= target) return k;
  return pm.vsplit_count();
}

std::vector<int> match_joints_by_name(const Scene& original, int original_skin, const Scene& result, int result_skin,
                                      const std::string& original_name, const std::string& result_name) {
  if (original_skin < 0 || std::size_t(original_skin) >= original.skins.size())
    throw Failure(original_name + ": no skin " + std::to_string(original_skin));
  if (result_skin < 0 || std::size_t(result_skin) >= result.skins.size())
    throw Failure(result_name + ": no skin " + std::to_string(result_skin));
  std::multimap<std::string, int> by_name;
  for (std::size_t n = 0; n < original.nodes.size(); ++n) by_name.emplace(original.nodes[n].name, int(n));
  const std::vector<int>& original_joints = original.skins[std::size_t(original_skin)].joints;
  const Skin& skin = result.skins[std::size_t(result_skin)];
  if (skin.inverse_bind.size() != skin.joints.size())
    throw Failure(result_name + ": skin " + std::to_string(result_skin) + " has " +
                  std::to_string(skin.inverse_bind.size()) + " inverse bind matrices for " +
                  std::to_string(skin.joints.size()) + " joints");
  std::vector<int> out;
  for (std::size_t j = 0; j < skin.joints.size(); ++j) {
    const int node = skin.joints[j];
    const std::string name =
        node >= 0 && std::size_t(node) < result.nodes.size() ? result.nodes[std::size_t(node)].name : std::string();
    const std::string where = "joint " + std::to_string(j) + " of skin " + std::to_string(result_skin) + " of " +
                              result_name + " (node " + std::to_string(node) + ", '" + name + "')";
    if (name.empty()) throw Failure(where + " has no name, so it cannot be matched to a node of " + original_name);
    auto [lo, hi] = by_name.equal_range(name);
    if (lo == hi) throw Failure(where + ": " + original_name + " has no node named '" + name + "'");
    std::vector<int> candidates;
    for (auto it = lo; it != hi; ++it) candidates.push_back(it->second);
    if (candidates.size() > 1) {
      std::vector<int> joints;
      for (int c : candidates)
        if (std::find(original_joints.begin(), original_joints.end(), c) != original_joints.end()) joints.push_back(c);
      if (joints.size() != 1)
        throw Failure(where + ": " + original_name + " has " + std::to_string(candidates.size()) + " nodes named '" +
                      name + "'; the match is ambiguous");
      candidates = joints;
    }
    out.push_back(candidates[0]);
  }
  return out;
}

std::vector<glm::mat4> matched_joint_matrices(const Skin& result_skin, const std::vector<int>& matched,
                                              const std::vector<glm::mat4>& original_globals) {
  std::vector<glm::mat4> out(matched.size(), glm::mat4(1.0f));
  for (std::size_t j = 0; j < matched.size() && j < result_skin.inverse_bind.size(); ++j)
    if (matched[j] >= 0 && std::size_t(matched[j]) < original_globals.size())
      out[j] = original_globals[std::size_t(matched[j])] * result_skin.inverse_bind[j];
  return out;
}

std::vector<glm::mat4> matched_bind_matrices(const Scene& original, int original_skin, const Skin& result_skin,
                                             const std::vector<int>& matched) {
  const Skin& os = original.skins.at(std::size_t(original_skin));
  const std::vector<glm::mat4> rest = global_transforms(original, rest_pose(original));
  std::vector<glm::mat4> out(matched.size(), glm::mat4(1.0f));
  for (std::size_t j = 0; j < matched.size() && j < result_skin.inverse_bind.size(); ++j) {
    const auto it = std::find(os.joints.begin(), os.joints.end(), matched[j]);
    if (it == os.joints.end() || std::size_t(it - os.joints.begin()) >= os.inverse_bind.size()) {
      if (matched[j] >= 0 && std::size_t(matched[j]) < rest.size())
        out[j] = rest[std::size_t(matched[j])] * result_skin.inverse_bind[j];
      continue;
    }
    const glm::mat4& ibm = os.inverse_bind[std::size_t(it - os.joints.begin())];
    out[j] = ibm == result_skin.inverse_bind[j] ? glm::mat4(1.0f) : glm::inverse(ibm) * result_skin.inverse_bind[j];
  }
  return out;
}

SkinnedMesh weld_by_position(const SkinnedMesh& mesh) {
  SkinnedMesh out;
  out.influences = mesh.influences;
  std::map<std::tuple<float, float, float>, uint32_t> first;
  std::vector<uint32_t> remap(mesh.positions.size());
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    const glm::vec3 p = mesh.positions[v] + glm::vec3(0.0f);  // -0 + 0 = +0: signed zeros weld
    auto [it, inserted] = first.try_emplace(std::make_tuple(p.x, p.y, p.z), uint32_t(out.positions.size()));
    if (inserted) {
      out.positions.push_back(mesh.positions[v]);
      out.joints.push_back(v < mesh.joints.size() ? mesh.joints[v] : JointSet{});
      out.weights.push_back(v < mesh.weights.size() ? mesh.weights[v] : WeightSet{});
    }
    remap[v] = it->second;
  }
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const uint32_t a = mesh.indices[t], b = mesh.indices[t + 1], c = mesh.indices[t + 2];
    if (a >= remap.size() || b >= remap.size() || c >= remap.size()) continue;
    const uint32_t ra = remap[a], rb = remap[b], rc = remap[c];
    if (ra == rb || rb == rc || ra == rc) continue;
    out.indices.insert(out.indices.end(), {ra, rb, rc});
  }
  return out;
}

MethodMeshes simplify_with(const Scene& scene, int skin, Method method, const std::vector<double>& fractions) {
  MethodMeshes out;
  out.method = method;
  const auto start = std::chrono::steady_clock::now();
  if (is_skelpm(method)) {
    auto built = build_progressive_meshes(scene, method_options(method));
    if (!built) throw Failure(std::string(method_name(method)) + ": " + built.error().message);
    out.build_ms = elapsed_ms(start);
    const ProgressiveMesh* domain = nullptr;
    for (const ProgressiveMesh& d : built->domains)
      if (d.skin == skin) domain = &d;
    if (!domain) throw Failure(std::string(method_name(method)) + ": no domain for skin " + std::to_string(skin));
    LodState state(*domain);
    for (double f : fractions) {
      const auto t0 = std::chrono::steady_clock::now();
      state.set_level(level_for_fraction(*domain, f));
      out.meshes.push_back(level_mesh(*domain, state));
      out.ms.push_back(out.build_ms + elapsed_ms(t0));
    }
    return out;
  }
  const SkinnedMesh original = domain_mesh(scene, skin);
  // meshopt_simplify only collapses edges between vertices that share an index: a mesh whose
  // triangles do not share vertices (Fox.glb stores every triangle on its own three) cannot be
  // simplified at all as it is, so, as a user would, weld by position first (the equivalent of
  // meshopt_generateShadowIndexBuffer over positions). Every model gets the same treatment; it
  // gives meshopt the freedom to collapse across UV seams, which only helps it on this metric.
  // kMeshoptIndexed keeps the index buffer as stored, for comparison. OpenMesh's baseline welds by
  // position itself.
  const SkinnedMesh input = method == Method::kMeshopt ? weld_by_position(original) : original;
  const double triangles = double(triangle_count(original));
  for (double f : fractions) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto target = std::size_t(std::llround(f * triangles));
    out.meshes.push_back(method == Method::kOpenMesh ? simplify_openmesh(input, target)
                                                     : simplify_meshopt(input, target));
    out.ms.push_back(elapsed_ms(t0));
  }
  out.build_ms = elapsed_ms(start);
  return out;
}

}  // namespace pm::eval
