// build_progressive_meshes: domains -> training poses -> collapses -> stream, per domain.
#include <algorithm>
#include <chrono>
#include <map>
#include <memory>

#include <algorithm>

#include "build_internal.h"
#include "parallel.h"
#include "pm/build.h"

namespace pm {
namespace {

detail::Affine to_affine(const glm::mat4& m) {
  detail::Affine a;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) a.m[r * 4 + c] = double(m[c][r]);
  return a;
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
// nullptr when every mesh has area; when no mesh has any, there is nothing to build.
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
    throw Failure("no triangles to simplify (all " + std::to_string(triangles) + " triangles have zero area)");
  }
  warnings.push_back("mesh " + flat + ": no triangle has area, passed through unsimplified");
  return kept;
}

}  // namespace

Expected<BuildResult> build_progressive_meshes(const Scene& input, const BuildOptions& options) {
  try {
    auto start = std::chrono::steady_clock::now();
    BuildResult result;
    const std::unique_ptr<Scene> filtered = without_flat_meshes(input, result.warnings);
    const Scene& scene = filtered ? *filtered : input;
    std::vector<detail::Domain> domains = detail::make_domains(scene);
    if (domains.empty()) return Error{"no triangles to simplify"};
    for (const detail::Domain& d : domains)
      if (d.skin >= 0) {
        result.poses = choose_poses(scene, d.skin, options.poses);
        break;
      }
    for (const detail::Domain& d : domains)
      if (d.skin >= 0 && result.poses.empty())
        return Error{"no training poses selected (enable the bind pose, frames or extremes)"};
    const std::vector<std::vector<glm::mat4>> scale_poses = detail::scale_poses(scene, result.poses);
    // Domains in parallel, each with its share of the threads; each writes its own slot.
    const int threads = detail::thread_count(options.threads);
    const int domain_threads = int(std::min<std::size_t>(std::size_t(threads), domains.size()));
    BuildOptions inner = options;
    inner.threads = std::max(1, threads / domain_threads);
    if (domains.size() > 1) inner.progress = nullptr;  // progress of one domain would mislead
    result.domains.resize(domains.size());
    result.stats.resize(domains.size());
    detail::parallel_for(domains.size(), domain_threads, [&](std::size_t i, int) {
      const detail::Domain& d = domains[i];
      detail::PoseJoints poses;
      if (d.skin < 0) {
        poses.push_back({to_affine(glm::mat4(1.0f))});
      } else {
        for (const PoseSpec& spec : result.poses) {
          std::vector<detail::Affine> joints;
          for (const glm::mat4& m : pose_joint_matrices(scene, d.skin, spec)) joints.push_back(to_affine(m));
          poses.push_back(std::move(joints));
        }
      }
      detail::Simplified s = detail::simplify(d, poses, inner);
      DomainStats& st = result.stats[i];
      st.triangles_in = d.face_wedges.size();
      st.degenerate_dropped = d.degenerate_dropped;
      st.locked_vertices = s.locked_vertices;
      st.non_manifold_faces = s.non_manifold_faces;
      result.domains[i] = detail::make_stream(scene, d, s);
      // Errors in world units, so one pixel budget and one split order serve every domain.
      st.world_scale = detail::world_scale(scene, d, scale_poses);
      for (float& e : result.domains[i].errors) e *= float(st.world_scale);
      st.triangles_base = result.domains[i].base_face_count();
    });
    result.milliseconds = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return result;
  } catch (const std::bad_alloc&) {
    return Error{"out of memory while building the progressive mesh"};
  } catch (const std::exception& e) {
    return Error{e.what()};
  }
}

}  // namespace pm
