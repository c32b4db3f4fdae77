#include "pmeval_compare.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "eval/plot.h"
#include "eval/quality.h"
#include "eval/whole_model.h"
#include "pm/gltf_import.h"
#include "pm/poses.h"

namespace fs = std::filesystem;

namespace pm::eval {
namespace {

struct Entry {
  std::string method;
  double fraction = 0.0;
  std::size_t triangles = 0;
  double ms = 0.0;
  ErrorSummary frames, random;
  SurfaceError bind;
  std::string note;
};

struct ModelReport {
  std::string name, path;
  std::size_t triangles = 0, joints = 0, clips = 0, frames = 0, randoms = 0;
  std::string training;  // skelpm's default training poses
  bool multi_part = false;  // scored whole (every part in the world)
  std::vector<Entry> entries;
};

const std::vector<std::pair<std::string, uint32_t>> kColours = {
    {"skelpm", 0xd62728},          {"bind-only", 0x1f77b4}, {"corrected-eq2", 0xe377c2}, {"printed-eq2", 0xff7f0e}, {"paper-placement", 0x9467bd},
    {"meshopt", 0x2ca02c},         {"meshopt-indexed", 0x8fd18f}, {"openmesh", 0x8c564b}, {"gltfpack", 0x17becf}};

std::string sci(double v) {
  if (!std::isfinite(v)) return "inf";
  char s[32];
  std::snprintf(s, sizeof s, "%.2e", v);
  return s;
}

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

double elapsed_ms(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since).count();
}

nlohmann::json summary_json(const ErrorSummary& s) {
  return {{"count", s.per_pose.size()},
          {"mean", {{"eq3", s.mean_eq3}, {"rms", s.mean_rms}, {"hausdorff", s.mean_hausdorff}}},
          {"max", {{"eq3", s.max_eq3}, {"rms", s.max_rms}, {"hausdorff", s.max_hausdorff}}}};
}

ModelReport measure_model(const std::string& path, const CompareOptions& o, const fs::path& scratch) {
  ModelReport r;
  r.path = path;
  r.name = fs::path(path).filename().string();
  auto scene = load_scene(path);
  if (!scene) throw Failure(scene.error().message);
  const int skin = main_skin(*scene);
  if (skin < 0) throw Failure(path + ": no skinned primitive");
  // A model of several parts is scored whole: every part posed in the world (rigid parts by their
  // nodes, skinned ones by their skins), one budget over all of it for skelpm.
  const WholeModel whole(*scene);
  r.multi_part = whole.multi_part();
  const SkinnedMesh original = r.multi_part ? whole.mesh(*scene) : domain_mesh(*scene, skin);
  const std::vector<PoseSpec> trained = choose_poses(*scene, skin, PoseOptions{});
  r.training = describe_poses(*scene, trained);
  const auto exclude = training_frames(trained);
  std::vector<EvalPose> frames = held_out_frames(*scene, skin, o.frames, 0.25, exclude);
  std::vector<EvalPose> randoms = random_poses(*scene, skin, o.random);
  std::vector<EvalPose> bind = {bind_pose(*scene, skin)};
  if (r.multi_part) {
    frames = whole.poses(*scene, std::move(frames));
    randoms = whole.poses(*scene, std::move(randoms));
    bind = whole.poses(*scene, std::move(bind));
  }
  r.triangles = triangle_count(original);
  r.joints = scene->skins[std::size_t(skin)].joints.size();
  r.clips = animated_clips(*scene, skin).size();
  r.frames = frames.size();
  r.randoms = randoms.size();

  auto score = [&](Entry& e, const SkinnedMesh& mesh, const std::vector<std::vector<glm::mat4>>& fj,
                   const std::vector<std::vector<glm::mat4>>& rj, const std::vector<std::vector<glm::mat4>>& bj) {
    e.triangles = triangle_count(mesh);
    e.frames = pose_error(original, mesh, frames, fj, o.samples, o.threads);
    e.random = pose_error(original, mesh, randoms, rj, o.samples, o.threads);
    e.bind = pose_error(original, mesh, bind, bj, o.samples, o.threads).per_pose.at(0);
  };

  auto add = [&](const MethodMeshes& made, const std::string& name, const std::string& note) {
    for (std::size_t f = 0; f < o.fractions.size(); ++f) {
      Entry e;
      e.method = name;
      e.fraction = o.fractions[f];
      e.ms = made.ms[f];
      e.note = note;
      score(e, made.meshes[f], {}, {}, {});
      r.entries.push_back(std::move(e));
    }
  };
  auto wanted = [&](const std::string& name) {
    return o.methods.empty() || std::find(o.methods.begin(), o.methods.end(), name) != o.methods.end();
  };
  for (Method m : all_methods()) {
    if (!wanted(method_name(m))) continue;
    if (!o.quiet) std::fprintf(stderr, "pmeval: %s: %s\n", r.name.c_str(), method_name(m));
    if (!r.multi_part) {
      add(simplify_with(*scene, skin, m, o.fractions), method_name(m), is_skelpm(m) ? "whole progressive mesh" : "");
      continue;
    }
    add(simplify_whole(*scene, whole, m, o.fractions), method_name(m),
        is_skelpm(m) ? "whole progressive mesh, one budget over the model" : "each part on its own");
    // What one ratio per domain gave before the model-wide budget.
    if (m == Method::kSkelpm)
      add(simplify_whole(*scene, whole, m, o.fractions, true), "skelpm-per-domain", "one ratio per domain");
  }

  if (!o.gltfpack.empty() && wanted("gltfpack")) {
    if (!o.quiet) std::fprintf(stderr, "pmeval: %s: gltfpack\n", r.name.c_str());
    for (double f : o.fractions) {
      Entry e;
      e.method = "gltfpack";
      e.fraction = f;
      const fs::path out = scratch / ("gltfpack_" + std::to_string(f) + "_" + r.name);
      char ratio[32];
      std::snprintf(ratio, sizeof ratio, "%.6g", f);
      // -noq: no quantization (KHR_mesh_quantization), so the output stays plain float glTF.
      const std::string cmd = quote(o.gltfpack) + " -i " + quote(path) + " -o " + quote(out.string()) + " -si " +
                              ratio + " -noq >/dev/null 2>&1";
      const auto t0 = std::chrono::steady_clock::now();
      const int rc = std::system(cmd.c_str());
      e.ms = elapsed_ms(t0);
      e.note = "whole process, file I/O included";
      if (rc != 0 || !fs::exists(out)) {
        e.note = "gltfpack failed (exit " + std::to_string(rc) + ")";
        e.triangles = 0;
        e.frames.mean_rms = e.random.mean_rms = std::numeric_limits<double>::infinity();
        r.entries.push_back(std::move(e));
        continue;
      }
      auto result = load_scene(out.string());
      if (!result) {  // gltfpack wrote something this importer refuses: scored like a failed run
        e.note = "gltfpack output unreadable (" + result.error().message + ")";
        e.triangles = 0;
        e.frames.mean_rms = e.random.mean_rms = std::numeric_limits<double>::infinity();
        r.entries.push_back(std::move(e));
        continue;
      }
      if (r.multi_part) {
        // gltfpack re-parents rigid meshes under new unnamed nodes: its whole model is posed by
        // its own hierarchy with every named node where ORIGINAL's is in the pose.
        const WholeModel rw(*result);
        std::vector<std::vector<glm::mat4>> fj, rj, bj;
        for (const EvalPose& p : frames) fj.push_back(rw.pose(*result, driven_globals(*scene, *result, p.globals)));
        for (const EvalPose& p : randoms) rj.push_back(rw.pose(*result, driven_globals(*scene, *result, p.globals)));
        for (const EvalPose& p : bind) bj.push_back(rw.pose(*result, driven_globals(*scene, *result, p.globals)));
        score(e, rw.mesh(*result), fj, rj, bj);
        r.entries.push_back(std::move(e));
        continue;
      }
      const int rskin = main_skin(*result);
      if (rskin < 0) throw Failure("gltfpack output for " + path + " has no skinned mesh");
      const std::vector<int> matched = match_joints_by_name(*scene, skin, *result, rskin, path, "gltfpack's output");
      const Skin& rs = result->skins[std::size_t(rskin)];
      std::vector<std::vector<glm::mat4>> fj, rj;
      for (const EvalPose& p : frames) fj.push_back(matched_joint_matrices(rs, matched, p.globals));
      for (const EvalPose& p : randoms) rj.push_back(matched_joint_matrices(rs, matched, p.globals));
      score(e, domain_mesh(*result, rskin), fj, rj, {matched_bind_matrices(*scene, skin, rs, matched)});
      r.entries.push_back(std::move(e));
    }
  }
  return r;
}

std::string markdown(const std::vector<ModelReport>& reports, const CompareOptions& o) {
  std::ostringstream s;
  s << "# Comparison: skelpm and what a user would pick instead\n\n";
  s << "Made by `" << o.command << "` (every figure below; rerun it to reproduce them).\n\n";
  s << "Error: RMS distance between the simplified and the original surface, both posed with the original's "
       "skeleton and sampled area-uniformly (" << o.samples << " points a side, fixed seed, exact point-to-triangle "
       "distances), divided by the bounding-box diagonal B of the posed original. **Animated**: mean (and max) over "
    << o.frames << " frames per clip at (i + 1/4) / " << o.frames
    << " of each clip, none of them a skelpm training frame (those sit at (i + 1/2) / K; any that coincided would be left out). **Random**: mean over "
    << o.random << " random poses (every joint turned by up to 30 degrees about a random axis). **Bind**: the bind "
       "pose. Eq. 3 is the paper's formula as printed (mean over the animated frames); Haus/B the Hausdorff distance "
       "over B.\n\n";
  s << "Methods: **skelpm** default (its training poses are listed per model; joint placement; weights "
       "(1-t) w1 + t w2 with t chosen with the position to minimise the multi-pose error); **bind-only** skelpm "
       "trained on the bind pose alone (Houle and Poulin); **corrected-eq2** t from the distances, the paper's "
       "Eq. 2 corrected (t = d1 / (d1 + d2)); **printed-eq2** the paper's Eq. 2 as printed (distances swapped); **paper-placement** the paper's per-pose placement; **meshopt** "
       "`meshopt_simplify` on the bind pose after welding by position (kept vertices' weights); "
       "**meshopt-indexed** the same on the index buffer as stored (UV/normal seams kept; it cannot simplify a "
       "mesh whose triangles share no vertices, such as Fox); **openmesh** OpenMesh's Decimater with ModQuadric on "
       "the bind pose (welded by position, weights carried); **gltfpack** `gltfpack -si R -noq` (its default error "
       "limit stops it early on some models). skelpm picks the smallest level with at least the target; the others "
       "aim at round(fraction x triangles) and may stop above or below it: compare the triangles column. "
       "Time: skelpm builds the whole progressive mesh once (every level), the others one run per row "
       "(gltfpack: the whole process, file I/O included).\n\n";
  for (const ModelReport& r : reports)
    if (r.multi_part) {
      s << "**Models of several parts** (" << r.name
        << " and any like it) are scored whole: every part posed in the world, rigid parts by their nodes, skinned "
           "ones by their skins, B the whole model's diagonal. skelpm spends **one budget over the model**: the model "
           "level (every domain's splits merged by the squared error each takes away per triangle) with at least "
           "the fraction of all triangles; "
           "**skelpm-per-domain** is skelpm with one ratio per domain (each domain's smallest level with the fraction "
           "of its own triangles), the simpler rule; meshopt and OpenMesh simplify each part on its own at the "
           "fraction, and gltfpack the whole file (its output posed by its own node hierarchy, each named node where "
           "the original's is).\n\n";
      break;
    }
  s << "![held-out animated RMS/B against triangles](compare.png)\n\n";
  for (const ModelReport& r : reports) {
    s << "## " << r.name << "\n\n" << r.triangles << " triangles, " << r.joints << " joints, " << r.clips
      << " animated clip(s): " << r.frames << " held-out frames, " << r.randoms
      << " random poses. skelpm's default training poses: " << r.training << ".\n\n";
    s << "| target | method | triangles | animated RMS/B | animated max | animated Eq.3 | animated Haus/B | random "
         "RMS/B | bind RMS/B | time (ms) |\n";
    s << "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (double f : o.fractions) {
      // Best animated mean at this fraction, in bold, among the rows that reached about the target
      // (a row stuck far above it has more triangles to spend and is marked instead).
      const double target = f * double(r.triangles);
      auto near_target = [&](const Entry& e) { return e.triangles > 0 && double(e.triangles) <= 1.1 * target + 2.0; };
      double best = std::numeric_limits<double>::infinity();
      for (const Entry& e : r.entries)
        if (e.fraction == f && near_target(e)) best = std::min(best, e.frames.mean_rms);
      for (const Entry& e : r.entries) {
        if (e.fraction != f) continue;
        const bool top = near_target(e) && e.frames.mean_rms == best;
        char ms[32];
        std::snprintf(ms, sizeof ms, "%.1f", e.ms);
        const std::string tris = std::to_string(e.triangles) + (e.triangles >= r.triangles ? " (not simplified)"
                                                                : !near_target(e) && e.triangles > 0 ? " (above target)"
                                                                                                     : "");
        s << "| " << std::lround(100 * f) << "% | " << (top ? "**" + e.method + "**" : e.method) << " | " << tris
          << " | " << (top ? "**" + sci(e.frames.mean_rms) + "**" : sci(e.frames.mean_rms)) << " | "
          << sci(e.frames.max_rms) << " | " << sci(e.frames.mean_eq3) << " | " << sci(e.frames.mean_hausdorff)
          << " | " << sci(e.random.mean_rms) << " | " << sci(e.bind.rms) << " | " << ms
          << (e.note.rfind("gltfpack failed", 0) == 0 ? " (" + e.note + ")" : "") << " |\n";
      }
    }
    s << "\n";
  }
  // Where skelpm's default stands.
  s << "## Summary: skelpm default against each alternative (animated / random mean RMS/B)\n\n";
  s << "Ratio of skelpm's error to the alternative's: below 1 means skelpm is better. \"not simplified\": the "
       "alternative left every triangle; a triangle count in brackets: it stopped more than 10% away from "
       "skelpm's count, so the two are not at the same budget.\n\n";
  s << "| model | target |";
  std::vector<std::string> others;
  for (const Entry& e : reports.empty() ? std::vector<Entry>{} : reports[0].entries)
    if (e.method != "skelpm" && std::find(others.begin(), others.end(), e.method) == others.end())
      others.push_back(e.method);
  for (const std::string& m : others) s << " " << m << " |";
  s << "\n|---|---|";
  for (std::size_t i = 0; i < others.size(); ++i) s << "---:|";
  s << "\n";
  for (const ModelReport& r : reports)
    for (double f : o.fractions) {
      const Entry* ours = nullptr;
      for (const Entry& e : r.entries)
        if (e.fraction == f && e.method == "skelpm") ours = &e;
      if (!ours) continue;
      s << "| " << r.name << " | " << std::lround(100 * f) << "% |";
      for (const std::string& m : others) {
        const Entry* theirs = nullptr;
        for (const Entry& e : r.entries)
          if (e.fraction == f && e.method == m) theirs = &e;
        char cell[96] = "-";
        if (theirs && theirs->triangles >= r.triangles) {
          std::snprintf(cell, sizeof cell, "not simplified");
        } else if (theirs && theirs->triangles > 0) {
          const int n = std::snprintf(cell, sizeof cell, "%.2f / %.2f", ours->frames.mean_rms / theirs->frames.mean_rms,
                                      ours->random.mean_rms / theirs->random.mean_rms);
          const double a = double(theirs->triangles), b = double(ours->triangles);
          if (std::abs(a - b) > 0.1 * b && n > 0)
            std::snprintf(cell + n, sizeof cell - std::size_t(n), " (%zu tris)", theirs->triangles);
        }
        s << " " << cell << " |";
      }
      s << "\n";
    }
  s << "\n";
  return s.str();
}

std::vector<Panel> panels(const std::vector<ModelReport>& reports, bool random) {
  std::vector<Panel> out;
  for (const ModelReport& r : reports) {
    Panel p;
    p.title = r.name + (random ? " (random poses)" : " (held-out frames)");
    p.x_label = "triangles";
    p.y_label = "mean RMS/B";
    for (const auto& [method, colour] : kColours) {
      Series s;
      s.name = method;
      s.rgb = colour;
      s.dashed = method == "meshopt-indexed" || method == "printed-eq2" || method == "corrected-eq2" ||
                 method == "paper-placement";
      std::vector<std::pair<double, double>> pts;
      // Rows that did not simplify at all (meshopt on Fox's unshared vertices, gltfpack stopped by
      // its error limit) are in the table, not on the chart.
      for (const Entry& e : r.entries)
        if (e.method == method && e.triangles > 0 && e.triangles < r.triangles)
          pts.emplace_back(double(e.triangles), random ? e.random.mean_rms : e.frames.mean_rms);
      if (pts.empty()) continue;
      std::sort(pts.begin(), pts.end());
      for (const auto& [x, y] : pts) s.x.push_back(x), s.y.push_back(y);
      p.series.push_back(std::move(s));
    }
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace

int run_compare(const CompareOptions& o) {
  if (o.models.empty()) throw Failure("--compare needs at least one model");
  fs::create_directories(o.out_dir);
  const fs::path scratch = fs::temp_directory_path() / ("pmeval-compare-" + std::to_string(getpid()));
  fs::create_directories(scratch);
  std::vector<ModelReport> reports;
  try {
    for (const std::string& m : o.models) reports.push_back(measure_model(m, o, scratch));
  } catch (...) {
    fs::remove_all(scratch);
    throw;
  }
  fs::remove_all(scratch);

  nlohmann::json j;
  j["command"] = o.command;
  j["samples"] = o.samples;
  j["frames_per_clip"] = o.frames;
  j["random_poses"] = o.random;
  for (const ModelReport& r : reports) {
    nlohmann::json mj{{"model", r.name},   {"path", r.path},       {"triangles", r.triangles},
                      {"joints", r.joints}, {"frames", r.frames}, {"random_poses", r.randoms},
                      {"skelpm_training_poses", r.training}};
    for (const Entry& e : r.entries)
      mj["results"].push_back({{"method", e.method},
                               {"fraction", e.fraction},
                               {"triangles", e.triangles},
                               {"ms", e.ms},
                               {"note", e.note},
                               {"frames", summary_json(e.frames)},
                               {"random", summary_json(e.random)},
                               {"bind", {{"eq3", e.bind.eq3}, {"rms", e.bind.rms}, {"hausdorff", e.bind.hausdorff}}}});
    j["models"].push_back(mj);
  }
  const fs::path dir(o.out_dir);
  auto write = [&](const fs::path& p, const std::string& text) {
    const fs::path tmp = p.string() + ".tmp";
    {
      std::ofstream f(tmp);
      f << text;
      if (!f) throw Failure("cannot write " + p.string());
    }
    fs::rename(tmp, p);
  };
  write(dir / "compare.json", j.dump(1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");
  write(dir / "compare.md", markdown(reports, o));
  const int columns = reports.size() > 1 ? 2 : 1;
  std::string error;
  if (!write_chart_png((dir / "compare.png").string(), panels(reports, false), columns, 760, 520, &error) ||
      !write_chart_png((dir / "compare_random.png").string(), panels(reports, true), columns, 760, 520, &error))
    throw Failure(error);

  if (!o.quiet) {
    for (const ModelReport& r : reports) {
      std::printf("%s: %zu triangles, %zu held-out frames, %zu random poses\n", r.name.c_str(), r.triangles, r.frames,
                  r.randoms);
      std::printf("  %-6s %-16s %6s %12s %12s %12s %10s\n", "target", "method", "tris", "anim RMS/B", "random RMS/B",
                  "bind RMS/B", "ms");
      for (const Entry& e : r.entries)
        std::printf("  %5.0f%% %-16s %6zu %12.3e %12.3e %12.3e %10.1f\n", 100 * e.fraction, e.method.c_str(),
                    e.triangles, e.frames.mean_rms, e.random.mean_rms, e.bind.rms, e.ms);
    }
    std::printf("pmeval: wrote %s, %s, %s, %s\n", (dir / "compare.md").c_str(), (dir / "compare.json").c_str(),
                (dir / "compare.png").c_str(), (dir / "compare_random.png").c_str());
  }
  return 0;
}

}  // namespace pm::eval
