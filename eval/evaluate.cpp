// pmeval's comparison (see evaluate.h), moved out of pmeval.cpp unchanged but for its printing.
#include "eval/evaluate.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "eval/metric.h"
#include "eval/posing.h"
#include "eval/quality.h"
#include "pm/container.h"
#include "pm/gltf_import.h"
#include "pm/lod_state.h"
#include "pm/skeleton.h"
#include "pm/split_order.h"

namespace pm::eval {
namespace {

using Fail = EvaluateError;

// One pose for both meshes.
struct PosePair {
  std::string label;
  std::string kind;  // "frame", "random", "bind"
  int clip = -1;
  float time = 0.0f;
  std::vector<glm::mat4> original, result;
  MorphWeights morph;  // per glTF mesh, both sides (a result keeps the input's mesh indices)
};

// The skinned domain of a scene with the most triangles.
int skinned_domain(const std::vector<ProgressiveMesh>& domains) {
  int best = -1;
  for (std::size_t d = 0; d < domains.size(); ++d)
    if (domains[d].skin >= 0 && (best < 0 || domains[d].face_count() > domains[std::size_t(best)].face_count()))
      best = int(d);
  return best;
}

nlohmann::json error_json(const SurfaceError& e) {
  return {{"eq3", e.eq3}, {"rms", e.rms}, {"hausdorff", e.hausdorff}, {"diagonal", e.diagonal}};
}

nlohmann::json summary_json(const ErrorSummary& s, const std::vector<PosePair>& poses, std::size_t first) {
  nlohmann::json per = nlohmann::json::array();
  for (std::size_t i = 0; i < s.per_pose.size(); ++i) {
    nlohmann::json e = error_json(s.per_pose[i]);
    const PosePair& p = poses[first + i];
    e["pose"] = p.label;
    if (p.clip >= 0) {
      e["clip"] = p.clip;
      e["time"] = p.time;
    }
    per.push_back(e);
  }
  return {{"count", s.per_pose.size()},
          {"mean", {{"eq3", s.mean_eq3}, {"rms", s.mean_rms}, {"hausdorff", s.mean_hausdorff}}},
          {"max", {{"eq3", s.max_eq3}, {"rms", s.max_rms}, {"hausdorff", s.max_hausdorff}}},
          {"per_pose", per}};
}


}  // namespace

Evaluation evaluate(const EvaluateOptions& options) {
  const std::string& original_path = options.original;
  const std::string& result_path = options.result;
  const int frames = options.frames, random = options.random, samples = options.samples, threads = options.threads;
  const bool bind_only = options.bind_only;
  // ORIGINAL: its largest skinned domain, skeleton and clips.
  auto original = load_scene(original_path);
  if (!original) throw Fail(original.error().message);
  const int skin = main_skin(*original);
  if (skin < 0) throw Fail(original_path + ": no skinned primitive to evaluate against");
  const SkinnedMesh original_mesh = domain_mesh(*original, skin);

  // RESULT: a container (every requested level) or a plain glTF (one mesh).
  // Read once (pm::open_model): a file listing the extension must pass the container's checks.
  auto opened = open_model(result_path);
  if (!opened) throw Fail(opened.error().message);
  const bool container = has_container_extension(opened->scene);
  Scene result_scene;
  std::vector<ProgressiveMesh> domains;
  std::vector<ClipTime> exclude;
  if (container) {
    auto& c = opened;
    result_scene = std::move(c->scene);
    domains = std::move(c->domains);
    // Training frames name the container's clips; ORIGINAL's are matched by name, else by index.
    for (const ClipTime& t : training_frames(c->training_poses)) {
      int clip = -1;
      if (t.clip >= 0 && std::size_t(t.clip) < result_scene.clips.size()) {
        const std::string& name = result_scene.clips[std::size_t(t.clip)].name;
        int matches = 0;
        for (std::size_t k = 0; k < original->clips.size(); ++k)
          if (original->clips[k].name == name) clip = int(k), ++matches;
        if (matches != 1) clip = std::size_t(t.clip) < original->clips.size() ? t.clip : -1;
      }
      if (clip >= 0) exclude.push_back({clip, t.time});
    }
  } else {
    if (!options.levels.empty() || !options.tris.empty() || !options.ratios.empty())
      throw Fail(result_path + " is not a progressive-mesh container: --levels, --tris and --ratios do not apply");
    result_scene = std::move(opened->scene);
  }
  const int domain = container ? skinned_domain(domains) : -1;
  const int result_skin = container ? (domain >= 0 ? domains[std::size_t(domain)].skin : -1) : main_skin(result_scene);
  if (result_skin < 0 || std::size_t(result_skin) >= result_scene.skins.size())
    throw Fail(result_path + ": no skinned mesh to evaluate");
  const Skin& rskin = result_scene.skins[std::size_t(result_skin)];
  const std::vector<int> matched =
      match_joints_by_name(*original, skin, result_scene, result_skin, original_path, result_path);

  // The meshes to score: one per requested level, or RESULT's skinned domain.
  struct Candidate {
    std::size_t level = 0;  // containers
    SkinnedMesh mesh;
  };
  std::vector<Candidate> candidates;
  if (container) {
    // Levels are the model's (every domain's splits in one order, as pmview and pmbuild count
    // them); the scored mesh is the skinned domain at the level the model level gives it.
    const ProgressiveMesh& pm = domains[std::size_t(domain)];
    const SplitOrder order(domains);
    std::vector<std::size_t> levels;
    if (!options.levels.empty()) {
      for (long l : options.levels) {
        if (l < 0 || std::size_t(l) > order.max_level())
          throw Fail("--levels: " + std::to_string(l) + " is not a level of " + result_path + " (0 .. " +
                     std::to_string(order.max_level()) + ")");
        levels.push_back(std::size_t(l));
      }
    } else if (!options.tris.empty()) {
      for (double t : options.tris)
        levels.push_back(order.level_with_triangles(t <= 0.0 ? 0 : std::size_t(std::ceil(t))));
    } else {
      const std::vector<double> ratios =
          options.ratios.empty() ? std::vector<double>{1.0, 0.5, 0.25, 0.1, 0.05} : options.ratios;
      for (double r : ratios) {
        if (!(r > 0.0 && r <= 1.0)) throw Fail("--ratios wants fractions in (0, 1]");
        levels.push_back(order.level_with_fraction(r));
      }
    }
    LodState state(pm);
    for (std::size_t l : levels) {
      state.set_level(order.domain_level(std::size_t(domain), l));
      candidates.push_back({l, level_mesh(pm, state)});
    }
  } else {
    candidates.push_back({0, domain_mesh(result_scene, result_skin)});
  }
  for (const Candidate& c : candidates)
    for (std::size_t v = 0; v < c.mesh.joints.size(); ++v)
      for (int k = 0; k < c.mesh.influences; ++k)
        if (c.mesh.weights[v][std::size_t(k)] != 0.0f && c.mesh.joints[v][std::size_t(k)] >= matched.size())
          throw Fail(result_path + ": a vertex uses joint " + std::to_string(c.mesh.joints[v][std::size_t(k)]) +
                     " of a skin with " + std::to_string(matched.size()) + " joints");

  // Poses: bind first, then held-out frames, then random poses.
  std::vector<PosePair> poses;
  {
    PosePair bind;
    bind.label = "bind";
    bind.kind = "bind";
    bind.original.assign(original->skins[std::size_t(skin)].joints.size(), glm::mat4(1.0f));
    bind.result = matched_bind_matrices(*original, skin, rskin, matched);
    bind.morph = morph_weights(*original, PoseSpec{});
    poses.push_back(std::move(bind));
  }
  std::size_t frame_count = 0, random_count = 0;
  if (!bind_only) {
    std::vector<EvalPose> made = held_out_frames(*original, skin, frames, 0.25, exclude);
    frame_count = made.size();
    std::vector<EvalPose> randoms = random_poses(*original, skin, random);
    random_count = randoms.size();
    made.insert(made.end(), randoms.begin(), randoms.end());
    for (EvalPose& e : made) {
      PosePair p;
      p.label = e.label;
      p.kind = e.clip >= 0 ? "frame" : "random";
      p.clip = e.clip;
      p.time = e.time;
      p.original = std::move(e.joints);
      p.result = matched_joint_matrices(rskin, matched, e.globals);
      p.morph = std::move(e.morph);
      poses.push_back(std::move(p));
    }
  }

  // Score every (candidate, pose) pair, spread over the cores. Each original pose is posed once.
  std::vector<TriangleMesh> posed_original(poses.size());
  for (std::size_t p = 0; p < poses.size(); ++p) posed_original[p] = pose(original_mesh, poses[p].original, poses[p].morph);
  std::vector<std::vector<SurfaceError>> errors(candidates.size(), std::vector<SurfaceError>(poses.size()));
  const std::size_t jobs = candidates.size() * poses.size();
  std::size_t workers = threads > 0 ? std::size_t(threads) : std::max(1u, std::thread::hardware_concurrency());
  workers = std::max<std::size_t>(1, std::min(workers, jobs));
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t i; (i = next.fetch_add(1)) < jobs;) {
      const std::size_t c = i / poses.size(), p = i % poses.size();
      errors[c][p] = surface_error(posed_original[p], pose(candidates[c].mesh, poses[p].result, poses[p].morph), samples);
    }
  };
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < workers; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();

  const std::size_t original_tris = triangle_count(original_mesh);
  std::size_t clips = animated_clips(*original, skin).size();
  Evaluation evaluation;
  evaluation.original_joints = original->skins[std::size_t(skin)].joints.size();
  evaluation.frame_count = frame_count;
  evaluation.random_count = random_count;
  evaluation.clips = clips;
  nlohmann::json out;
  out["original"] = original_path;
  out["result"] = result_path;
  out["container"] = container;
  out["samples"] = samples;
  out["original_triangles"] = original_tris;
  out["joints_matched"] = matched.size();
  nlohmann::json exclude_j = nlohmann::json::array();
  for (const ClipTime& t : exclude) exclude_j.push_back({{"clip", t.clip}, {"time", t.time}});
  out["training_frames"] = exclude_j;
  const std::size_t first_frame = 1, first_random = 1 + frame_count;
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    const std::vector<SurfaceError>& e = errors[c];
    const SurfaceError& bind = e[0];
    const ErrorSummary fr = summarize({e.begin() + std::ptrdiff_t(first_frame), e.begin() + std::ptrdiff_t(first_random)});
    const ErrorSummary rnd = summarize({e.begin() + std::ptrdiff_t(first_random), e.end()});
    const std::size_t tris = triangle_count(candidates[c].mesh);
    nlohmann::json lj;
    if (container) lj["level"] = candidates[c].level;
    lj["triangles"] = tris;
    lj["bind"] = error_json(bind);
    lj["frames"] = summary_json(fr, poses, first_frame);
    if (!rnd.per_pose.empty()) lj["random"] = summary_json(rnd, poses, first_random);
    out["levels"].push_back(lj);
  }
  evaluation.figures = std::move(out);
  return evaluation;
}

}  // namespace pm::eval
