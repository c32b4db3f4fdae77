// Runtime benchmark: vsplit + ecol throughput of LodState and a full refine from the base mesh to
// the finest level, on the largest real model (BCN_Epileptic) and the hand asset subdivided
// twice (4x and 16x the triangles).
//   ./build/bench/pm_runtime_bench   (see README, section Viewer, for the figures)
#include <benchmark/benchmark.h>

#include <map>
#include <stdexcept>

#include "pm/build.h"
#include "pm/gltf_import.h"
#include "pm/lod_state.h"

namespace {

pm::Scene load(const std::string& name) {
  std::string path = name == "hand" ? std::string(PM_SOURCE_DIR) + "/assets/hand.glb"
                                    : std::string(PM_SHARED_MODELS) + "/" + name + ".glb";
  auto scene = pm::load_scene(path);
  if (!scene) throw std::runtime_error(scene.error().message);
  return std::move(*scene);
}

// Each triangle split in four at its edge midpoints (as bench/build_bench.cpp's helper).
pm::Scene subdivided(const pm::Scene& in) {
  pm::Scene out = in;
  for (pm::Primitive& p : out.primitives) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      uint32_t m = uint32_t(p.positions.size());
      p.positions.push_back(0.5f * (p.positions[a] + p.positions[b]));
      if (!p.normals.empty()) p.normals.push_back(glm::normalize(p.normals[a] + p.normals[b]));
      if (!p.uvs.empty()) p.uvs.push_back(0.5f * (p.uvs[a] + p.uvs[b]));
      if (!p.weights.empty()) {
        pm::JointSet j{};
        pm::WeightSet w{};
        int n = 0;
        for (uint32_t v : {a, b})
          for (int k = 0; k < pm::kMaxInfluences; ++k) {
            if (p.weights[v][k] <= 0.0f) continue;
            int m2 = 0;
            while (m2 < n && j[m2] != p.joints[v][k]) ++m2;
            if (m2 == n && n < pm::kMaxInfluences) j[n++] = p.joints[v][k];
            if (m2 < pm::kMaxInfluences) w[m2] += 0.5f * p.weights[v][k];
          }
        p.joints.push_back(j);
        p.weights.push_back(w);
      }
      mid.emplace(key, m);
      return m;
    };
    std::vector<uint32_t> idx;
    for (std::size_t t = 0; t + 2 < p.indices.size(); t += 3) {
      uint32_t a = p.indices[t], b = p.indices[t + 1], c = p.indices[t + 2];
      uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      idx.insert(idx.end(), {a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca});
    }
    p.indices = std::move(idx);
  }
  return out;
}

const pm::ProgressiveMesh& stream(const std::string& name) {
  static std::map<std::string, pm::ProgressiveMesh> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  pm::Scene s = name == "hand4x" ? subdivided(load("hand")) : name == "hand16x" ? subdivided(subdivided(load("hand"))) : load(name);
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
