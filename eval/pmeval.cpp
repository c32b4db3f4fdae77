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
#include "eval/evaluate.h"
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


  pm::eval::EvaluateOptions eo;
  eo.original = original_path;
  eo.result = result_path;
  if (!levels_text.empty()) eo.levels = parse_list<long>(levels_text, "--levels");
  if (!tris_text.empty()) eo.tris = parse_list<double>(tris_text, "--tris");
  if (!ratios_text.empty()) eo.ratios = parse_list<double>(ratios_text, "--ratios");
  eo.frames = frames;
  eo.random = random;
  eo.samples = samples;
  eo.bind_only = bind_only;
  eo.threads = threads;
  const pm::eval::Evaluation evaluation = pm::eval::evaluate(eo);
  const nlohmann::json& out = evaluation.figures;
  const bool container = out["container"].get<bool>();
  const std::size_t original_tris = out["original_triangles"].get<std::size_t>();
  const std::size_t matched = out["joints_matched"].get<std::size_t>();
  const std::size_t frame_count = evaluation.frame_count, random_count = evaluation.random_count, clips = evaluation.clips;

  // Report.
  if (!quiet) {
    std::printf("pmeval: %s (%zu triangles, %zu joints) vs %s (%s, %zu joints matched by name)\n",
                original_path.c_str(), original_tris, evaluation.original_joints,
                result_path.c_str(), container ? "progressive-mesh container" : "glTF", matched);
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
  for (const nlohmann::json& lj : out["levels"]) {
    if (quiet) break;
    const nlohmann::json& bind = lj["bind"];
    if (container) std::printf("%7zu", lj["level"].get<std::size_t>());
    std::printf("%7zu | %9.3e %9.3e %9.3e", lj["triangles"].get<std::size_t>(), bind["eq3"].get<double>(),
                bind["rms"].get<double>(), bind["hausdorff"].get<double>());
    auto group = [](const nlohmann::json* g, const char* which) {
      if (!g || (*g)["count"].get<std::size_t>() == 0) return std::printf(" | %-29s", "(no poses)");
      const nlohmann::json& v = (*g)[which];
      return std::printf(" | %9.3e %9.3e %9.3e", v["eq3"].get<double>(), v["rms"].get<double>(), v["hausdorff"].get<double>());
    };
    const nlohmann::json* fr = &lj["frames"];
    const nlohmann::json* rnd = lj.contains("random") ? &lj["random"] : nullptr;
    if (!bind_only) {
      group(fr, "mean");
      group(fr, "max");
    }
    if (random_count) {
      group(rnd, "mean");
      group(rnd, "max");
    }
    std::printf("\n");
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
