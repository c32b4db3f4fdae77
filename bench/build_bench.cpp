// Build-time benchmark: full progressive-mesh builds with 1..32 training poses, beside
// meshoptimizer's meshopt_simplify and OpenMesh's Decimater on the same mesh in the same run.
//   ./build/bench/pm_bench --benchmark_filter=Build   (docs/performance.md has the figures)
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
  o.threads = 1;  // one core: the figures the targets are stated in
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
// Every core (BuildOptions::threads = 0), for the scaling figure.
void BM_Build_BCN_AllThreads(benchmark::State& state) {
  const pm::Scene& scene = model("BCN_Epileptic");
  pm::BuildOptions o = options_for(int(state.range(0)), scene.clips.size());
  o.threads = 0;
  for (auto _ : state) {
    auto r = pm::build_progressive_meshes(scene, o);
    if (!r) {
      state.SkipWithError(r.error().message.c_str());
      return;
    }
    benchmark::DoNotOptimize(r->domains.data());
  }
}
BENCHMARK(BM_Build_BCN_AllThreads)->Arg(16)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Build_Hand)->Arg(1)->Arg(8)->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Build_BCN)->Arg(1)->Arg(8)->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Build_Hand4x)->Arg(1)->Arg(16)->Unit(benchmark::kMillisecond);

// Scale: the hand subdivided to 88k and 353k triangles (16 poses), and the ties of issue 9: a flat
// plane (every cost zero), the same with 1% height noise, and a box of six coplanar sides. Time
// per triangle should stay flat as the count grows (the counters give it).
void BM_Build_Hand16x(benchmark::State& s) {
  static pm::Scene big = subdivided(subdivided(model("hand")));
  build_bench(s, big);
}
void BM_Build_Hand64x(benchmark::State& s) {
  static pm::Scene big = subdivided(subdivided(subdivided(model("hand"))));
  build_bench(s, big);
}
void BM_Build_FlatPlane(benchmark::State& s) { build_bench(s, pm::bench::flat_grid(int(s.range(0)))); }
void BM_Build_NoisyPlane(benchmark::State& s) { build_bench(s, pm::bench::flat_grid(int(s.range(0)), 0.01f)); }
void BM_Build_GridBox(benchmark::State& s) { build_bench(s, pm::bench::grid_box(int(s.range(0)))); }
BENCHMARK(BM_Build_Hand16x)->Arg(16)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Build_Hand64x)->Arg(16)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_Build_FlatPlane)->Arg(100)->Arg(200)->Arg(400)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Build_NoisyPlane)->Arg(100)->Arg(200)->Arg(400)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Build_GridBox)->Arg(40)->Arg(80)->Arg(160)->Unit(benchmark::kMillisecond);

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
