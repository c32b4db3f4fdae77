// Build-time benchmark: full progressive-mesh builds with 1..32 training poses, beside
// meshoptimizer's meshopt_simplify and OpenMesh's Decimater on the same mesh in the same run.
//   ./build/bench/pm_bench --benchmark_filter=Build   (see README for the figures)
#include <benchmark/benchmark.h>

#include <map>
#include <stdexcept>

#include "eval/baselines.h"
#include "eval/posing.h"
#include "pm/build.h"
#include "pm/gltf_import.h"
#include "bench_models.h"

namespace {

const pm::Scene& model(const std::string& name) {
  static std::map<std::string, pm::Scene> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  return cache.emplace(name, pm::bench::load_model(name)).first->second;
}

using pm::bench::subdivided;

// Poses: 1 = bind; otherwise bind + 6 extremes (from 8 on) + frames to make up the count.
pm::BuildOptions options_for(int poses, std::size_t clips) {
  pm::BuildOptions o;
  o.poses.extremes = poses >= 8 ? 6 : 0;
  int frames = poses - 1 - o.poses.extremes;
  o.poses.frames_per_clip = clips ? int((frames + clips - 1) / clips) : 0;
  o.poses.max_poses = poses;
  return o;
}

void build_bench(benchmark::State& state, const pm::Scene& scene) {
  pm::BuildOptions o = options_for(int(state.range(0)), scene.clips.size());
  std::size_t tris = 0, poses = 0;
  for (auto _ : state) {
    auto r = pm::build_progressive_meshes(scene, o);
    if (!r) {
      state.SkipWithError(r.error().message.c_str());
      return;
    }
    tris = 0;
    for (auto& d : r->domains) tris += d.face_count();
    poses = r->poses.size();
    benchmark::DoNotOptimize(r->domains.data());
  }
  state.counters["triangles"] = double(tris);
  state.counters["poses"] = double(poses);
  state.counters["tri_poses_per_s"] = benchmark::Counter(double(tris * poses), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Build_Hand(benchmark::State& s) { build_bench(s, model("hand")); }
void BM_Build_BCN(benchmark::State& s) { build_bench(s, model("BCN_Epileptic")); }
void BM_Build_Hand4x(benchmark::State& s) {
  static pm::Scene big = subdivided(model("hand"));
  build_bench(s, big);
}
BENCHMARK(BM_Build_Hand)->Arg(1)->Arg(8)->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Build_BCN)->Arg(1)->Arg(8)->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Build_Hand4x)->Arg(1)->Arg(16)->Unit(benchmark::kMillisecond);

// The tools a user would otherwise pick, bind pose, to the same coarsest size skelpm reaches.
void baseline_bench(benchmark::State& state, const pm::Scene& scene, bool meshopt) {
  pm::eval::SkinnedMesh mesh = pm::eval::domain_mesh(scene, scene.primitives[0].skin);
  const std::size_t target = mesh.indices.size() / 3 / 20;
  std::size_t out = 0;
  for (auto _ : state) {
    pm::eval::SkinnedMesh r = meshopt ? pm::eval::simplify_meshopt(mesh, target) : pm::eval::simplify_openmesh(mesh, target);
    out = r.indices.size() / 3;
    benchmark::DoNotOptimize(r.indices.data());
  }
  state.counters["triangles_out"] = double(out);
}
void BM_Meshopt_Hand(benchmark::State& s) { baseline_bench(s, model("hand"), true); }
void BM_Meshopt_BCN(benchmark::State& s) { baseline_bench(s, model("BCN_Epileptic"), true); }
void BM_OpenMesh_Hand(benchmark::State& s) { baseline_bench(s, model("hand"), false); }
void BM_OpenMesh_BCN(benchmark::State& s) { baseline_bench(s, model("BCN_Epileptic"), false); }
BENCHMARK(BM_Meshopt_Hand)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Meshopt_BCN)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OpenMesh_Hand)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OpenMesh_BCN)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
