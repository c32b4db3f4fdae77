// pmeval: how far a simplified skinned model strays from the original while it animates.
//
//   pmeval ORIGINAL.glb RESULT.glb [--levels a,b | --tris N,M | --ratios f,g] [--frames N]
//          [--random N] [--samples N] [--bind] [--threads N] [--json out.json]
//   pmeval --compare MODEL.glb... [--fractions 0.5,0.25,0.1,0.05] [--out-dir docs] [--no-gltfpack]
//
// RESULT's geometry is posed with ORIGINAL's skeleton and clips (RESULT's skin joints matched to
// ORIGINAL's nodes by name, RESULT's own inverse bind matrices), so a tool that rewrites the
// animation cannot hide error. Per pose: Eq. 3 as printed, RMS/B and Hausdorff/B (B: bounding-box
// diagonal of the posed original), then mean and max over the poses. Poses: held-out animation
// frames (for a progressive-mesh container, its recorded training frames are left out), the bind
// pose separately, and optionally random poses.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "eval/metric.h"
#include "eval/posing.h"
#include "eval/quality.h"
#include "pm/container.h"
#include "pm/gltf_import.h"
#include "pm/lod_state.h"
#include "pm/skeleton.h"
#include "pm/split_order.h"
#include "pmeval_compare.h"
#include "pmeval_gate.h"

namespace {

using namespace pm;
using namespace pm::eval;

struct Fail {
  std::string message;
};

// Whether the glTF at `path` (.glb or .gltf) lists the progressive-mesh extension as used.

template <class T>
std::vector<T> parse_list(const std::string& text, const std::string& option) {
  std::vector<T> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::istringstream is(item);
    T v{};
    if (!(is >> v) || !is.eof()) throw Fail{option + " wants a comma-separated list of numbers, got '" + text + "'"};
    out.push_back(v);
  }
  if (out.empty()) throw Fail{option + " is empty"};
  return out;
}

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

int run(int argc, char** argv) {
  CLI::App app{"pmeval: error of a simplified skinned glTF against its original, over animation frames it was "
               "not built from (Eq. 3, RMS/B, Hausdorff/B)"};
  app.set_help_flag("-h,--help", "Print this help and exit");
  std::string original_path, result_path, levels_text, tris_text, ratios_text, json_path, fractions_text,
      out_dir = "docs", gltfpack = "gltfpack";
  int frames = 10, random = 0, samples = 20000, threads = 0;
  bool bind_only = false, quiet = false, compare = false, no_gltfpack = false, gate = false;
  std::string methods_text;
  std::vector<std::string> files;
  app.add_option("FILES", files,
                 "ORIGINAL RESULT: the original skinned .glb/.gltf (skeleton and clips are taken from it) and a "
                 "simplified model (a skelpm container or any skinned glTF); with --compare: the models");
  app.add_flag("--compare", compare,
               "Run every method (skelpm settings, meshoptimizer, OpenMesh, gltfpack) on each model given at "
               "--fractions and write compare.md, compare.json, compare.png and compare_random.png to --out-dir");
  app.add_option("--fractions", fractions_text, "--compare: triangle fractions (default 0.5,0.25,0.1,0.05)");
  app.add_option("--out-dir", out_dir, "--compare: folder for the table and charts")->capture_default_str();
  app.add_option("--gltfpack", gltfpack, "--compare: the gltfpack executable")->capture_default_str();
  app.add_option("--methods", methods_text, "--compare: only these methods, e.g. skelpm,meshopt,openmesh,gltfpack (default all)");
  app.add_flag("--gate", gate,
               "REFERENCE.json NEW.json (pmeval --compare output): pass when the geometric mean of skelpm's new / "
               "reference RMS/B is <= 1.00 over all cells, <= 1.03 per model, no cell > 1.15 and skelpm leads every "
               "cell it led (exit 1 on a fail)");
  app.add_flag("--no-gltfpack", no_gltfpack, "--compare: leave gltfpack out");
  auto* levels_opt =
      app.add_option("--levels", levels_text, "Container model levels (splits applied over every domain in one order, 0 = coarsest), e.g. 0,100,500");
  auto* tris_opt = app.add_option("--tris", tris_text, "Container model levels with at least N triangles over every domain, e.g. 500,1000")
                       ->excludes(levels_opt);
  app.add_option("--ratios", ratios_text, "Container levels with at least this fraction of the triangles, e.g. 0.5,0.1")
      ->excludes(levels_opt)
      ->excludes(tris_opt);
  app.add_option("--frames", frames, "Frames per animation clip (a regular grid at (i + 1/4) / N of each clip)")
      ->capture_default_str()
      ->check(CLI::Range(0, 100000));
  auto* random_opt = app.add_option("--random", random, "Also score this many random poses (every joint turned up to 30 degrees; --compare: default 8)")
      ->capture_default_str()
      ->check(CLI::Range(0, 100000));
  auto* samples_opt = app.add_option("--samples", samples, "Surface samples per mesh and pose (--compare: default 10000)")
                          ->capture_default_str()
                          ->check(CLI::Range(1, 100000000));
  app.add_flag("--bind", bind_only, "Score the bind pose only");
  app.add_option("--threads", threads, "Threads (0 = every core)")->capture_default_str()->check(CLI::Range(0, 1024));
  app.add_option("--json", json_path, "Also write every figure, per pose, as JSON");
  app.add_flag("-q,--quiet", quiet, "Print nothing but errors");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << "pmeval: " << e.what() << " (pmeval -h lists the options)\n";
    return 1;
  }
  if (gate) {
    if (files.size() != 2) throw Fail{"--gate wants REFERENCE.json and NEW.json (got " + std::to_string(files.size()) + " files)"};
    return run_gate(files[0], files[1]);
  }
  if (compare) {
    CompareOptions co;
    if (!methods_text.empty()) {
      std::stringstream ss(methods_text);
      for (std::string m; std::getline(ss, m, ',');) co.methods.push_back(m);
    }
    co.models = files;
    if (!fractions_text.empty()) co.fractions = parse_list<double>(fractions_text, "--fractions");
    for (double f : co.fractions)
      if (!(f > 0.0 && f <= 1.0)) throw Fail{"--fractions wants fractions in (0, 1]"};
    co.frames = frames;
    co.random = random_opt->count() ? random : 8;
    co.samples = samples_opt->count() ? samples : 10000;
    co.threads = threads;
    co.out_dir = out_dir;
    co.gltfpack = no_gltfpack ? "" : gltfpack;
    co.quiet = quiet;
    co.command = "pmeval";
    for (int i = 1; i < argc; ++i) co.command += std::string(" ") + argv[i];
    if (co.models.empty()) throw Fail{"--compare needs the models to compare, e.g. pmeval --compare assets/hand.glb"};
    return run_compare(co);
  }
  if (files.size() != 2)
    throw Fail{"wants ORIGINAL and RESULT (got " + std::to_string(files.size()) + " files; pmeval -h lists the options)"};
  original_path = files[0];
  result_path = files[1];

  // ORIGINAL: its largest skinned domain, skeleton and clips.
  auto original = load_scene(original_path);
  if (!original) throw Fail{original.error().message};
  const int skin = main_skin(*original);
  if (skin < 0) throw Fail{original_path + ": no skinned primitive to evaluate against"};
  const SkinnedMesh original_mesh = domain_mesh(*original, skin);

  // RESULT: a container (every requested level) or a plain glTF (one mesh).
  // Read once (pm::open_model): a file listing the extension must pass the container's checks.
  auto opened = open_model(result_path);
  if (!opened) throw Fail{opened.error().message};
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
    if (!levels_text.empty() || !tris_text.empty() || !ratios_text.empty())
      throw Fail{result_path + " is not a progressive-mesh container: --levels, --tris and --ratios do not apply"};
    result_scene = std::move(opened->scene);
  }
  const int domain = container ? skinned_domain(domains) : -1;
  const int result_skin = container ? (domain >= 0 ? domains[std::size_t(domain)].skin : -1) : main_skin(result_scene);
  if (result_skin < 0 || std::size_t(result_skin) >= result_scene.skins.size())
    throw Fail{result_path + ": no skinned mesh to evaluate"};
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
    if (!levels_text.empty()) {
      for (long l : parse_list<long>(levels_text, "--levels")) {
        if (l < 0 || std::size_t(l) > order.max_level())
          throw Fail{"--levels: " + std::to_string(l) + " is not a level of " + result_path + " (0 .. " +
                     std::to_string(order.max_level()) + ")"};
        levels.push_back(std::size_t(l));
      }
    } else if (!tris_text.empty()) {
      for (double t : parse_list<double>(tris_text, "--tris"))
        levels.push_back(order.level_with_triangles(t <= 0.0 ? 0 : std::size_t(std::ceil(t))));
    } else {
      const std::vector<double> ratios =
          ratios_text.empty() ? std::vector<double>{1.0, 0.5, 0.25, 0.1, 0.05} : parse_list<double>(ratios_text, "--ratios");
      for (double r : ratios) {
        if (!(r > 0.0 && r <= 1.0)) throw Fail{"--ratios wants fractions in (0, 1]"};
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
          throw Fail{result_path + ": a vertex uses joint " + std::to_string(c.mesh.joints[v][std::size_t(k)]) +
                     " of a skin with " + std::to_string(matched.size()) + " joints"};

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

  // Report.
  const std::size_t original_tris = triangle_count(original_mesh);
  std::size_t clips = animated_clips(*original, skin).size();
  if (!quiet) {
    std::printf("pmeval: %s (%zu triangles, %zu joints) vs %s (%s, %zu joints matched by name)\n",
                original_path.c_str(), original_tris, original->skins[std::size_t(skin)].joints.size(),
                result_path.c_str(), container ? "progressive-mesh container" : "glTF", matched.size());
    if (bind_only)
      std::printf("poses: bind only; %d samples a side\n", samples);
    else
      std::printf("poses: bind + %zu held-out frames (%d per clip x %zu clips, %zu coinciding with training frames left out)%s; %d samples a side\n",
                  frame_count, frames, clips, std::size_t(frames) * clips - frame_count,
                  random_count ? (" + " + std::to_string(random_count) + " random poses").c_str() : "", samples);
    std::printf("%s | %-29s", container ? "              " : "       ", "bind pose");
    if (!bind_only) std::printf(" | %-29s | %-29s", "held-out frames: mean", "held-out frames: max");
    if (random_count) std::printf(" | %-29s | %-29s", "random poses: mean", "random poses: max");
    std::printf("\n");
    std::string cols = " |      Eq.3     RMS/B    Haus/B";
    std::printf("%s%7s%s%s%s\n", container ? "  level" : "", "tris", cols.c_str(),
                bind_only ? "" : (cols + cols).c_str(), random_count ? (cols + cols).c_str() : "");
  }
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
    if (!quiet) {
      if (container) std::printf("%7zu", candidates[c].level);
      std::printf("%7zu | %9.3e %9.3e %9.3e", tris, bind.eq3, bind.rms, bind.hausdorff);
      auto group = [](const ErrorSummary& g, bool max) {
        if (g.per_pose.empty()) return std::printf(" | %-29s", "(no poses)");
        return max ? std::printf(" | %9.3e %9.3e %9.3e", g.max_eq3, g.max_rms, g.max_hausdorff)
                   : std::printf(" | %9.3e %9.3e %9.3e", g.mean_eq3, g.mean_rms, g.mean_hausdorff);
      };
      if (!bind_only) {
        group(fr, false);
        group(fr, true);
      }
      if (random_count) {
        group(rnd, false);
        group(rnd, true);
      }
      std::printf("\n");
    }
    nlohmann::json lj;
    if (container) lj["level"] = candidates[c].level;
    lj["triangles"] = tris;
    lj["bind"] = error_json(bind);
    lj["frames"] = summary_json(fr, poses, first_frame);
    if (!rnd.per_pose.empty()) lj["random"] = summary_json(rnd, poses, first_random);
    out["levels"].push_back(lj);
  }
  if (!json_path.empty()) {
    const std::string tmp = json_path + ".tmp";
    {
      std::ofstream f(tmp);
      f << out.dump(1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
      if (!f) {
        std::remove(tmp.c_str());
        throw Fail{"cannot write " + json_path};
      }
    }
    if (std::rename(tmp.c_str(), json_path.c_str()) != 0) {
      std::remove(tmp.c_str());
      throw Fail{"cannot write " + json_path};
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const Fail& f) {
    std::cerr << "pmeval: " << f.message << "\n";
  } catch (const std::exception& e) {
    std::cerr << "pmeval: " << e.what() << "\n";
  } catch (...) {
    std::cerr << "pmeval: unexpected error\n";
  }
  return 1;
}
