#include "eval/whole_model.h"

#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <string>

#include "eval/baselines.h"
#include "pm/build.h"
#include "pm/lod_state.h"
#include "pm/skeleton.h"
#include "pm/split_order.h"

namespace pm::eval {

WholeModel::WholeModel(const Scene& scene) {
  for (const Skin& s : scene.skins) {
    skin_offset_.push_back(joints_);
    joints_ += s.joints.size();
  }
  node_joint_.assign(scene.nodes.size(), -1);
  std::set<int> skins, meshes;
  for (const Primitive& p : scene.primitives) {
    if (p.indices.empty()) continue;
    if (p.skin >= 0) {
      skins.insert(p.skin);
    } else if (p.node >= 0 && std::size_t(p.node) < scene.nodes.size()) {
      meshes.insert(p.mesh);
      if (node_joint_[std::size_t(p.node)] < 0) {
        node_joint_[std::size_t(p.node)] = int(joints_++);
        static_nodes_.push_back(p.node);
      }
    }
  }
  parts_ = skins.size() + meshes.size();
}

SkinnedMesh WholeModel::remap(const Primitive& p, SkinnedMesh m) const {
  if (p.skin >= 0) {
    const auto offset = uint16_t(skin_offset_[std::size_t(p.skin)]);
    for (std::size_t v = 0; v < m.joints.size(); ++v)
      for (int k = 0; k < kMaxInfluences; ++k)
        if (m.weights[v][k] != 0.0f) m.joints[v][k] = uint16_t(m.joints[v][k] + offset);
    m.influences = std::max(m.influences, 4);
  } else {
    JointSet j{};
    WeightSet w{};
    j[0] = uint16_t(p.node >= 0 ? node_joint_[std::size_t(p.node)] : 0);
    w[0] = 1.0f;
    m.joints.assign(m.positions.size(), j);
    m.weights.assign(m.positions.size(), w);
    m.influences = 4;
  }
  return m;
}

SkinnedMesh WholeModel::primitive(const Scene& scene, std::size_t index) const {
  const Primitive& p = scene.primitives[index];
  SkinnedMesh m;
  m.positions = p.positions;
  m.indices = p.indices;
  for (std::size_t i = 0; i < p.positions.size(); ++i) {
    m.joints.push_back(i < p.joints.size() ? p.joints[i] : JointSet{});
    m.weights.push_back(i < p.weights.size() ? p.weights[i] : WeightSet{});
  }
  m.influences = 4 * std::max(1, p.influence_sets);
  return remap(p, std::move(m));
}

namespace {
void append(SkinnedMesh& out, const SkinnedMesh& m) {
  const auto offset = uint32_t(out.positions.size());
  out.positions.insert(out.positions.end(), m.positions.begin(), m.positions.end());
  out.joints.insert(out.joints.end(), m.joints.begin(), m.joints.end());
  out.weights.insert(out.weights.end(), m.weights.begin(), m.weights.end());
  for (uint32_t i : m.indices) out.indices.push_back(i + offset);
  out.influences = std::max(out.influences, m.influences);
}
}  // namespace

SkinnedMesh WholeModel::mesh(const Scene& scene) const {
  SkinnedMesh out;
  out.influences = 4;
  for (std::size_t i = 0; i < scene.primitives.size(); ++i) {
    const Primitive& p = scene.primitives[i];
    if (p.indices.empty() || (p.skin < 0 && p.node < 0)) continue;
    append(out, primitive(scene, i));
  }
  return out;
}

SkinnedMesh WholeModel::domain(const Scene& scene, const ProgressiveMesh& pm, std::size_t level) const {
  LodState state(pm);
  state.set_level(level);
  SkinnedMesh m = level_mesh(pm, state);
  // The domain's first primitive says where it hangs (every primitive of a domain shares its
  // skin, and a static domain is one mesh on one node).
  for (const Primitive& p : scene.primitives)
    if (p.mesh == pm.primitives.front().mesh && p.index == pm.primitives.front().primitive) return remap(p, std::move(m));
  throw Failure("a domain's primitive is not in the scene");
}

std::vector<glm::mat4> WholeModel::pose(const Scene& scene, const std::vector<glm::mat4>& globals) const {
  std::vector<glm::mat4> out;
  out.reserve(joints_);
  for (std::size_t k = 0; k < scene.skins.size(); ++k) {
    const std::vector<glm::mat4> j = joint_matrices(scene, int(k), globals);
    out.insert(out.end(), j.begin(), j.end());
  }
  for (int n : static_nodes_) out.push_back(globals[std::size_t(n)]);
  return out;
}

std::vector<EvalPose> WholeModel::poses(const Scene& scene, std::vector<EvalPose> poses) const {
  for (EvalPose& p : poses) {
    if (p.globals.empty()) p.globals = global_transforms(scene, rest_pose(scene));
    p.joints = pose(scene, p.globals);
  }
  return poses;
}

std::vector<glm::mat4> driven_globals(const Scene& original, const Scene& result,
                                      const std::vector<glm::mat4>& original_globals) {
  std::map<std::string, std::size_t> by_name;
  for (std::size_t n = 0; n < original.nodes.size(); ++n)
    if (!original.nodes[n].name.empty()) by_name.try_emplace(original.nodes[n].name, n);
  const std::vector<glm::mat4> rest = global_transforms(result, rest_pose(result));
  std::vector<glm::mat4> out(result.nodes.size());
  std::vector<uint8_t> done(result.nodes.size(), 0);
  // Parents first, whatever the node order (the importer has rejected cycles).
  std::function<void(std::size_t)> place = [&](std::size_t n) {
    if (done[n]) return;
    const Node& node = result.nodes[n];
    auto named = node.name.empty() ? by_name.end() : by_name.find(node.name);
    if (named != by_name.end()) {
      out[n] = original_globals[named->second];
    } else if (node.parent >= 0) {
      const auto p = std::size_t(node.parent);
      place(p);
      out[n] = out[p] * glm::inverse(rest[p]) * rest[n];
    } else {
      out[n] = rest[n];
    }
    done[n] = 1;
  };
  for (std::size_t n = 0; n < result.nodes.size(); ++n) place(n);
  return out;
}

MethodMeshes simplify_whole(const Scene& scene, const WholeModel& whole, Method method,
                            const std::vector<double>& fractions, bool one_ratio_per_domain) {
  using clock = std::chrono::steady_clock;
  auto ms_since = [](clock::time_point t) { return std::chrono::duration<double, std::milli>(clock::now() - t).count(); };
  MethodMeshes out;
  out.method = method;
  const auto start = clock::now();
  if (is_skelpm(method)) {
    auto built = build_progressive_meshes(scene, method_options(method));
    if (!built) throw Failure(std::string(method_name(method)) + ": " + built.error().message);
    out.build_ms = ms_since(start);
    const SplitOrder order(built->domains);
    for (double f : fractions) {
      const auto t0 = clock::now();
      const std::size_t level = order.level_with_fraction(f);
      SkinnedMesh m;
      for (std::size_t d = 0; d < built->domains.size(); ++d) {
        const ProgressiveMesh& pm = built->domains[d];
        append(m, whole.domain(scene, pm, one_ratio_per_domain ? level_for_fraction(pm, f) : order.domain_level(d, level)));
      }
      out.meshes.push_back(std::move(m));
      out.ms.push_back(out.build_ms + ms_since(t0));
    }
    return out;
  }
  // The baselines simplify each primitive on its own at the fraction, as gltfpack does with the
  // meshes of a file and as a user of a per-mesh simplifier would.
  out.meshes.resize(fractions.size());
  out.ms.assign(fractions.size(), 0.0);
  for (std::size_t i = 0; i < scene.primitives.size(); ++i) {
    const Primitive& p = scene.primitives[i];
    if (p.indices.empty() || (p.skin < 0 && p.node < 0)) continue;
    const SkinnedMesh original = whole.primitive(scene, i);
    const SkinnedMesh input = method == Method::kMeshopt ? weld_by_position(original) : original;
    for (std::size_t k = 0; k < fractions.size(); ++k) {
      const auto t0 = clock::now();
      const auto target = std::size_t(std::llround(fractions[k] * double(triangle_count(original))));
      append(out.meshes[k], method == Method::kOpenMesh ? simplify_openmesh(input, target) : simplify_meshopt(input, target));
      out.ms[k] += ms_since(t0);
    }
  }
  out.build_ms = ms_since(start);
  return out;
}

}  // namespace pm::eval
