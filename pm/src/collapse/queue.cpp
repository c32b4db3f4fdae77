// The collapse queue: every edge costed once (on every thread), then collapses cheapest first,
// the edges around each one re-costed lazily, in passes until none is left (see simplifier.h).
#include <algorithm>
#include <vector>

#include "simplifier.h"

namespace pm::detail {

void Simplifier::push_edges(uint32_t v) {
  neighbours(v, &ring_);
  for (uint32_t n : ring_) evaluate_and_push(v, n);
}

// The edges around b after `gone` collapsed into it. One whose kinds stayed and that was queued
// before (as (b, n) or (gone, n)) waits at the lower of its old costs, marked dirty (the higher
// is not a safe bound: it delays collapses that got cheaper, 8% worse on Fox at 10%); the others (new kinds can
// lower a cost: a seam broken frees a vertex) are costed now.
void Simplifier::recost_after_collapse(uint32_t b, uint32_t gone) {
  neighbours(b, &ring_);
  for (uint32_t n : ring_) {
    double bound = -1.0;
    for (uint64_t key : {edge_key(b, n), edge_key(gone, n)}) {
      auto it = last_cost_.find(key);
      if (it != last_cost_.end()) bound = bound < 0.0 ? it->second : std::min(bound, it->second);
    }
    last_cost_.erase(edge_key(gone, n));
    if (std::find(rekinded_.begin(), rekinded_.end(), n) != rekinded_.end()) continue;  // push_edges(n)
    if (b_rekinded_) bound = -1.0;
    if (bound >= 0.0) {
      Place p;
      p.cost = bound;
      push(p, b, n, true);
    } else {
      evaluate_and_push(b, n);
    }
  }
}

// Every edge costed, on every thread (each edge into its own slot), then queued in edge order:
// the queue is the same whatever the thread count.
void Simplifier::push_all_edges() {
  const std::size_t V = x_.size();
  std::vector<std::pair<uint32_t, uint32_t>> edges;
  std::vector<uint32_t> ns;
  for (uint32_t v = 0; v < V; ++v) {
    if (!alive_[v] || vf_[v].empty()) continue;
    neighbours(v, &ns);
    for (uint32_t n : ns)
      if (n > v) edges.emplace_back(v, n);
  }
  // Own forms are made lazily; made here first so the threads only read them.
  parallel_for(V, threads_, [&](std::size_t v, int) {
    if (alive_[v] && !vf_[v].empty()) own_form(uint32_t(v));
  });
  std::vector<Place> places(edges.size());
  std::vector<uint8_t> ok(edges.size());
  std::vector<EdgeScratch> scratch(threads_);
  parallel_for(edges.size(), threads_, [&](std::size_t i, int worker) {
    ok[i] = evaluate(scratch[worker], edges[i].first, edges[i].second, &places[i]);
  });
  for (std::size_t i = 0; i < edges.size(); ++i)
    if (ok[i]) push(places[i], edges[i].first, edges[i].second);
}

Simplified Simplifier::run() {
  init_mesh();
  classify();
  init_quadrics();
  const std::size_t V = x_.size();
  std::size_t done = 0, limit = opt_.max_collapses;
  std::size_t possible = V;
  // Passes: an edge refused for legality may become legal once its neighbourhood changes, so
  // when the heap runs dry every edge is tried again until a pass collapses nothing.
  for (int pass = 0; pass < 16 && done < limit; ++pass) {
    heap_ = {};
    candidates_.clear();
    free_slots_.clear();
    pushes_ = 0;
    last_cost_.clear();
    push_all_edges();
    std::size_t before = done;
    while (!heap_.empty() && done < limit) {
      const Candidate e = candidates_[heap_.top().candidate];
      free_slots_.push_back(heap_.top().candidate);
      heap_.pop();
      if (!alive_[e.a] || !alive_[e.b] || version_[e.a] != e.va || version_[e.b] != e.vb) continue;
      if (e.dirty) {
        evaluate_and_push(e.a, e.b);
        continue;
      }
      Place place = e.place;
      uint32_t a = e.a, b = e.b, fixed = b;
      if (mode(a, b, &fixed, !place.breaks_seam) == Mode::kFixed && fixed == a) std::swap(a, b);
      if (a != e.a) {  // keep t relative to the (a, b) order used below
        place.t_attr = 1.0 - place.t_attr;
        place.t_weight = 1.0 - place.t_weight;
      }
      JointSet j;
      WeightSet w;
      bool exact;
      blend_weights(a, b, place.t_weight, &j, &w, &exact);
      if (!legal(a, b, place, j, w)) {
        Place alt;
        if (a == e.a && legal_alternative(sc_, a, b, place, &alt)) push(alt, a, b);
        continue;
      }
      collapse(a, b, place, j, w);
      ++done;
      if (opt_.progress && done % 1024 == 0) opt_.progress(done, possible);
      recost_after_collapse(b, a);
      for (uint32_t v : rekinded_) push_edges(v);
    }
    if (done == before) break;
  }

  Simplified out;
  out.wedges = std::move(wedges_);
  out.face_wedges = fw_;
  out.face_alive = face_alive_;
  out.ecols = std::move(ecols_);
  for (uint32_t v = 0; v < V; ++v) out.locked_vertices += alive_[v] && !vf_[v].empty() && kind_[v] == Kind::kLocked;
  out.non_manifold_faces = non_manifold_faces_;
  return out;
}

Simplified simplify(const Domain& domain, const PoseJoints& poses, const BuildOptions& options,
                    const std::vector<glm::dvec3>& morph) {
  if (poses.empty()) throw Failure("no training poses");
  if (!morph.empty() && morph.size() != domain.positions.size() * poses.size())
    throw Failure("morph displacements: " + std::to_string(morph.size()) + " for " +
                  std::to_string(domain.positions.size()) + " vertices in " + std::to_string(poses.size()) + " poses");
  Simplifier s(domain, poses, options, morph);
  return s.run();
}

}  // namespace pm::detail
