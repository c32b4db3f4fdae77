// Runtime benchmark: vsplit + ecol throughput of LodState and a full refine from the base mesh to
// the finest level, on the largest real model (BCN_Epileptic) and the hand asset subdivided
// twice (4x and 16x the triangles).
//   ./build/bench/pm_runtime_bench   (docs/performance.md has the figures)
#include <benchmark/benchmark.h>

#include <map>
#include <stdexcept>

#include "pm/build.h"
#include "pm/gltf_import.h"
#include "pm/lod_state.h"
#include "bench_models.h"

namespace {

using pm::bench::load_model;
using pm::bench::subdivided;

const pm::ProgressiveMesh& stream(const std::string& name) {
  static std::map<std::string, pm::ProgressiveMesh> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  pm::Scene s = name == "hand4x" ? subdivided(load_model("hand")) : name == "hand16x" ? subdivided(subdivided(load_model("hand"))) : load_model(name);
  auto r = pm::build_progressive_meshes(s, {});
  if (!r) throw std::runtime_error(r.error().message);
  return cache.emplace(name, r->domains[0]).first->second;
}

// Every split then every collapse: 2 n records per iteration.
void throughput(benchmark::State& state, const std::string& name) {
  const pm::ProgressiveMesh& pm = stream(name);
  pm::LodState s(pm);
  const std::size_t n = pm.vsplit_count();
  for (auto _ : state) {
    s.refine(n);
    s.coarsen(n);
    benchmark::DoNotOptimize(s.indices().data());
  }
  state.counters["records_per_s"] = benchmark::Counter(double(2 * n), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["corners_per_record"] = double(pm.corners.size()) / double(n);
  state.counters["triangles"] = double(pm.face_count());
}

// Base mesh to finest, one call.
void full_refine(benchmark::State& state, const std::string& name) {
  const pm::ProgressiveMesh& pm = stream(name);
  pm::LodState s(pm);
  for (auto _ : state) {
    state.PauseTiming();
    s.set_level(0);
    state.ResumeTiming();
    s.refine(pm.vsplit_count());
    benchmark::DoNotOptimize(s.indices().data());
  }
  state.counters["triangles"] = double(pm.face_count());
  state.counters["vsplits"] = double(pm.vsplit_count());
}

void BM_VsplitEcol_BCN(benchmark::State& s) { throughput(s, "BCN_Epileptic"); }
void BM_VsplitEcol_Hand16x(benchmark::State& s) { throughput(s, "hand16x"); }
void BM_FullRefine_BCN(benchmark::State& s) { full_refine(s, "BCN_Epileptic"); }
void BM_FullRefine_Hand4x(benchmark::State& s) { full_refine(s, "hand4x"); }
void BM_FullRefine_Hand16x(benchmark::State& s) { full_refine(s, "hand16x"); }
BENCHMARK(BM_VsplitEcol_BCN)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_VsplitEcol_Hand16x)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FullRefine_BCN)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FullRefine_Hand4x)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FullRefine_Hand16x)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
