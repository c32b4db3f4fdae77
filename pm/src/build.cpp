// build_progressive_meshes: domains -> training poses -> collapses -> stream, per domain.
#include <chrono>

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

}  // namespace

Expected<BuildResult> build_progressive_meshes(const Scene& scene, const BuildOptions& options) {
  try {
    auto start = std::chrono::steady_clock::now();
    BuildResult result;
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
