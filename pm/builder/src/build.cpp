// build_progressive_meshes: domains -> training poses -> collapses -> stream, per domain.
#include <algorithm>
#include <chrono>
#include <map>
#include <memory>
#include <cmath>
#include <limits>
#include <sstream>

#include "build_internal.h"
#include "parallel.h"
#include "pm/build.h"
#include "pm/poses.h"

namespace pm {
namespace {

detail::Affine to_affine(const glm::mat4& m) {
  detail::Affine a;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) a.m[r * 4 + c] = double(m[c][r]);
  return a;
}

// Bind-space morph displacement of every vertex of `d` in every pose (vertex * poses + pose):
// the primitive's node's morph weights in that pose times the vertex's POSITION deltas. Empty when
// the domain has no POSITION deltas.
std::vector<glm::dvec3> morph_offsets(const Scene& scene, const detail::Domain& d, const std::vector<PoseSpec>& poses) {
  const detail::AttributeLayout& layout = d.attributes;
  std::vector<std::size_t> slots;
  for (std::size_t s = 0; s < layout.slots.size(); ++s)
    if (layout.slots[s].kind == AttributeKind::kMorph && layout.slots[s].name == "POSITION" && layout.slots[s].components == 3)
      slots.push_back(s);
  if (slots.empty()) return {};
  const std::size_t P = poses.size();
  std::vector<std::vector<std::vector<float>>> weights(P);  // pose, domain primitive, target
  for (std::size_t p = 0; p < P; ++p)
    for (int pi : d.primitives) weights[p].push_back(pose_morph_weights(scene, scene.primitives[std::size_t(pi)].node, poses[p]));
  std::vector<glm::dvec3> out(d.positions.size() * P, glm::dvec3(0.0));
  std::vector<char> done(d.positions.size(), 0);
  for (const detail::DomainWedge& w : d.wedges) {  // a vertex's wedges share their POSITION deltas
    if (done[w.vertex]) continue;
    done[w.vertex] = 1;
    for (std::size_t p = 0; p < P; ++p)
      for (std::size_t s : slots) {
        const std::vector<float>& tw = weights[p][w.primitive];
        const auto target = std::size_t(layout.slots[s].target);
        if (target >= tw.size() || tw[target] == 0.0f) continue;
        const float* delta = w.attrs.data() + layout.offset[s];
        out[w.vertex * P + p] += double(tw[target]) * glm::dvec3(delta[0], delta[1], delta[2]);
      }
  }
  return out;
}

// True when some triangle has a non-zero area as stored (relative to its longest edge).
bool has_area(const Primitive& p) {
  for (std::size_t t = 0; t + 2 < p.indices.size(); t += 3) {
    const glm::dvec3 a(p.positions[p.indices[t]]), b(p.positions[p.indices[t + 1]]), c(p.positions[p.indices[t + 2]]);
    const double longest = std::max({glm::length(b - a), glm::length(c - b), glm::length(a - c)});
    if (glm::length(glm::cross(b - a, c - a)) > 1e-12 * longest * longest) return true;
  }
  return false;
}

// A mesh none of whose triangles has area has no shape to keep: it is left out of the build (the
// writers then copy it unchanged) with a warning. Returns the scene without such meshes, or
// nullptr when every mesh has area; when no mesh has any, the scene has no primitive left and the
// build has no domain (the whole file passes through).
std::unique_ptr<Scene> without_flat_meshes(const Scene& scene, std::vector<std::string>& warnings) {
  std::map<int, bool> area;  // glTF mesh -> some primitive has area
  for (const Primitive& p : scene.primitives) area[p.mesh] = area[p.mesh] || has_area(p);
  std::string flat;
  for (const auto& [mesh, any] : area)
    if (!any) flat += (flat.empty() ? "" : ", ") + std::to_string(mesh);
  if (flat.empty()) return nullptr;
  auto kept = std::make_unique<Scene>(scene);
  std::erase_if(kept->primitives, [&](const Primitive& p) { return !area[p.mesh]; });
  if (kept->primitives.empty()) {
    std::size_t triangles = 0;
    for (const Primitive& p : scene.primitives) triangles += p.indices.size() / 3;
    warnings.push_back("all " + std::to_string(triangles) + " triangles have zero area: nothing to simplify, the model is passed through unsimplified");
  } else {
    warnings.push_back("mesh " + flat + ": no triangle has area, passed through unsimplified");
  }
  return kept;
}

// Saturating a * b.
std::size_t mul(std::size_t a, std::size_t b) {
  return b != 0 && a > std::numeric_limits<std::size_t>::max() / b ? std::numeric_limits<std::size_t>::max() : a * b;
}
std::size_t add(std::size_t a, std::size_t b) {
  return a > std::numeric_limits<std::size_t>::max() - b ? std::numeric_limits<std::size_t>::max() : a + b;
}

std::string describe_pose(const Scene& scene, std::size_t index, const PoseSpec& p) {
  std::ostringstream s;
  s << "training pose " << index;
  if (p.kind == PoseSpec::Kind::kFrame) {
    s << " (animation " << p.clip;
    if (p.clip >= 0 && std::size_t(p.clip) < scene.clips.size() && !scene.clips[std::size_t(p.clip)].name.empty())
      s << " '" << scene.clips[std::size_t(p.clip)].name << "'";
    s << " at " << p.time << " s)";
  } else if (p.kind == PoseSpec::Kind::kExtreme) {
    s << " (extreme rotation of " << (p.joint < 0 ? std::string("every joint") : "joint " + std::to_string(p.joint)) << ")";
  }
  return s.str();
}

// "joint node N 'name'": joint j of `skin`, as messages name it.
std::string joint_node(const Scene& scene, int skin, std::size_t j) {
  const int node = scene.skins[std::size_t(skin)].joints[j];
  const std::string& name = scene.nodes[std::size_t(node)].name;
  return "joint node " + std::to_string(node) + (name.empty() ? "" : " '" + name + "'");
}

// A pose evaluated from finite inputs can still overflow (huge translations, scale chains, cubic
// tangents): refused here, naming what overflowed, rather than simplified as NaN.
// Bind-space positions are within +-1e18 (the importer); a finite skinning matrix can still
// place them far past it (a 1e30 inverse bind scale), where squared lengths overflow a float and
// the output would carry infinite errors: `extent` is the domain's largest |coordinate|, and
// |M x| <= 3 max|M_linear| |x| + max|t| bounds where a vertex can go.
void check_pose(const Scene& scene, int skin, std::size_t index, const PoseSpec& spec, const std::vector<glm::mat4>& joints,
                double extent) {
  for (std::size_t j = 0; j < joints.size(); ++j)
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        if (!std::isfinite(joints[j][c][r])) {
          throw Failure(describe_pose(scene, index, spec) + ": the skinning matrix of " + joint_node(scene, skin, j) +
                        " is not finite (the pose overflows a float)");
        }
  for (std::size_t j = 0; j < joints.size(); ++j) {
    double linear = 0.0, shift = 0.0;
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) linear = std::max(linear, double(std::abs(joints[j][c][r])));
    for (int r = 0; r < 3; ++r) shift = std::max(shift, double(std::abs(joints[j][3][r])));
    if (3.0 * linear * extent + shift > 1e18) {
      std::ostringstream s;
      s << describe_pose(scene, index, spec) << ": the skinning matrix of " << joint_node(scene, skin, j)
        << " places vertices beyond +-1e18 (scale " << linear
        << ", translation " << shift << ")";
      throw Failure(s.str());
    }
  }
}

}  // namespace

std::size_t build_memory_estimate(std::size_t vertices, std::size_t faces, std::size_t poses, std::size_t joints) {
  // Per vertex and pose: the quadric (44 B, float about the vertex) and the posed position (12 B);
  // per pose and joint: the affine matrix (96 B) and its float source (64 B); per vertex and face:
  // the input, the connectivity, queue and stream. Fitted to the whole-process peak
  // (`/usr/bin/time -v pmbuild -q --threads 1 -i w.glb -o o.glb` at --max-poses 12 and the
  // default 24 poses, w.glb made by `pm_subdivide Testwuson 2` and 3): what is left besides the
  // quadrics and positions is 400-600 B per vertex and face, so 700 leaves a margin. Measured 71,
  // 83, 261, 296 MiB where this gives 80, 100, 316, 392; at 12 poses the peak is already the
  // writing of the container (the output serialised and read back), which this does not count
  // apart.
  return add(add(mul(mul(vertices, poses), 56), mul(mul(poses, joints), 160)), mul(add(vertices, faces), 700));
}

Expected<BuildResult> build_progressive_meshes(const Scene& input, const BuildOptions& options) {
  try {
    auto start = std::chrono::steady_clock::now();
    BuildResult result;
    const std::unique_ptr<Scene> filtered = without_flat_meshes(input, result.warnings);
    const Scene& scene = filtered ? *filtered : input;
    std::vector<detail::Domain> domains = detail::make_domains(scene);
    if (domains.empty() && !filtered)
      result.warnings.push_back("every triangle is degenerate once vertices at one position are welded: nothing to "
                                "simplify, the model is passed through unsimplified");
    for (const detail::Domain& d : domains)
      if (d.skin >= 0) {
        result.poses = choose_poses(scene, d.skin, options.poses);
        break;
      }
    for (const detail::Domain& d : domains)
      if (d.skin >= 0 && result.poses.empty())
        return Error{"no training poses selected (enable the bind pose, frames or extremes)"};
    const std::vector<std::vector<glm::mat4>> scale_poses = detail::scale_poses(scene, result.poses);
    for (const detail::Domain& d : domains) {
      const std::size_t pose_count = d.skin < 0 ? 1 : result.poses.size();
      const std::size_t joints = d.skin < 0 ? 1 : scene.skins[std::size_t(d.skin)].joints.size();
      const std::size_t need = build_memory_estimate(d.positions.size(), d.face_wedges.size(), pose_count, joints);
      if (need > options.memory_budget)
        return Error{"the build needs about " + std::to_string(need >> 20) + " MB (" + std::to_string(d.positions.size()) +
                     " vertices x " + std::to_string(pose_count) + " training poses), over the memory budget of " +
                     std::to_string(options.memory_budget >> 20) + " MB (use fewer training poses or a larger budget)"};
    }
    // Domains in parallel, each with its share of the threads; each writes its own slot.
    const int threads = detail::thread_count(options.threads);
    const int domain_threads = std::max(1, int(std::min<std::size_t>(std::size_t(threads), domains.size())));
    BuildOptions inner = options;
    inner.threads = std::max(1, threads / domain_threads);
    if (domains.size() > 1) inner.progress = nullptr;  // progress of one domain would mislead
    result.domains.resize(domains.size());
    result.stats.resize(domains.size());
    std::vector<std::vector<PoseSpec>> static_shapes(domains.size());  // per domain: its own slot
    detail::parallel_for(domains.size(), domain_threads, [&](std::size_t i, int) {
      detail::Domain& d = domains[i];
      detail::PoseJoints poses;
      std::vector<glm::dvec3> morph;
      if (d.skin < 0) {
        // A static mesh's shapes: as it rests, and with each morph target at weight 1.
        std::vector<PoseSpec> specs(1);
        for (const VertexAttribute& a : d.attributes.slots)
          for (int k = int(specs.size()) - 1; options.poses.morphs && a.kind == AttributeKind::kMorph && k <= a.target; ++k) {
            PoseSpec p;
            p.kind = PoseSpec::Kind::kMorph;
            p.target = k;
            specs.push_back(p);
          }
        poses.assign(specs.size(), {to_affine(glm::mat4(1.0f))});
        morph = morph_offsets(scene, d, specs);
        if (specs.size() > 1) static_shapes[i] = specs;
      } else {
        const float bind_scale = float(detail::bind_pose_scale(scene, d));
        double extent = 0.0;
        for (const glm::dvec3& p : d.positions) extent = std::max({extent, std::abs(p.x), std::abs(p.y), std::abs(p.z)});
        for (std::size_t k = 0; k < result.poses.size(); ++k) {
          std::vector<glm::mat4> matrices = pose_joint_matrices(scene, d.skin, result.poses[k]);
          const PoseSpec::Kind kind = result.poses[k].kind;
          if (bind_scale != 1.0f && (kind == PoseSpec::Kind::kBind || kind == PoseSpec::Kind::kMorph))
            for (glm::mat4& m : matrices) m = glm::mat4(glm::mat3(bind_scale)) * m;
          check_pose(scene, d.skin, k, result.poses[k], matrices, extent);
          std::vector<detail::Affine> joints;
          for (const glm::mat4& m : matrices) joints.push_back(to_affine(m));
          poses.push_back(std::move(joints));
        }
        morph = morph_offsets(scene, d, result.poses);
      }
      DomainStats& st = result.stats[i];
      st.triangles_in = d.face_wedges.size();
      st.degenerate_dropped = d.degenerate_dropped;
      // Errors in world units, so one pixel budget and one split order serve every domain.
      st.world_scale = detail::world_scale(scene, d, scale_poses);
      detail::Simplified s = detail::simplify(d, poses, inner, morph);  // takes d's vertices and faces
      st.locked_vertices = s.locked_vertices;
      st.non_manifold_faces = s.non_manifold_faces;
      result.domains[i] = detail::make_stream(scene, d, s);
      for (float& e : result.domains[i].errors) e *= float(st.world_scale);
      const double scale4 = std::pow(st.world_scale, 4.0);  // area x squared distance
      for (float& c : result.domains[i].costs)
        c = float(std::min(double(c) * scale4, double(std::numeric_limits<float>::max())));
      st.triangles_base = result.domains[i].base_face_count();
    });
    // Without a skin the first static mesh's shapes are the training poses.
    for (std::vector<PoseSpec>& shapes : static_shapes)
      if (result.poses.empty() && !shapes.empty()) result.poses = std::move(shapes);
    result.milliseconds = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return result;
  } catch (const std::bad_alloc&) {
    return Error{"out of memory while building the progressive mesh"};
  } catch (const std::exception& e) {
    return Error{e.what()};
  }
}

}  // namespace pm
