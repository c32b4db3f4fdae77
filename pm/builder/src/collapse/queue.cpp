// The collapse queue: every edge costed once (on every thread), then popped cheapest first, the
// edges around each collapse re-costed lazily (see simplifier.h).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "../parallel.h"
#include "simplifier.h"

namespace pm::detail {

// Empties the queue for a pass, its arrays' memory kept.
void clear(CollapseQueue& q) {
  q.heap.clear();
  q.candidates.clear();
  q.free_slots.clear();
  q.pushes = 0;
  q.edges.clear();
}

namespace {

// The cost a candidate is ordered by: its own with the last 32 of its 52 mantissa bits cleared
// (truncation keeps the order). Costs made from float quadrics and positions differ in those bits
// with any change of arithmetic (a sum in another order, a quadric moved instead of rebuilt in
// each pose), and symmetric shapes (a robot's cylinders and boxes) have many collapses of one
// cost: the bits decided which of them went first. Cleared, the tie rules of HeapEntry decide.
// (Measured on the corpus gate: the robot's figures 1.019 of the reference before, 1.008 with
// this, where a plain change of rounding moved them to 1.034.)
double queue_cost(double cost) {
  if (!std::isfinite(cost)) return cost;
  uint64_t bits;
  std::memcpy(&bits, &cost, sizeof bits);
  bits &= ~((uint64_t(1) << 32) - 1);
  std::memcpy(&cost, &bits, sizeof bits);
  return cost;
}

}  // namespace

void push(CollapseQueue& q, const CollapseMesh& m, const Place& place, uint32_t a, uint32_t b, bool dirty) {
  const QueuedCandidate c{glm::vec3(place.x), a, place.t_weight, b, m.version[a], m.version[b], place.breaks_seam, dirty};
  const uint64_t key = edge_key(a, b);
  EdgeState* known = q.edges.find(key);
  const bool queued = known && known->slot != QuadHeap<HeapEntry>::kAbsent;
  uint32_t slot;
  if (queued) {
    slot = known->slot;
  } else if (q.free_slots.empty()) {
    slot = uint32_t(q.candidates.size());
    q.candidates.emplace_back();
  } else {
    slot = q.free_slots.back();
    q.free_slots.pop_back();
  }
  q.candidates[slot] = c;
  const glm::dvec3 e = m.x[b] - m.x[a];
  const HeapEntry entry{queue_cost(place.cost), float(glm::dot(e, e)), slot, q.pushes++};
  if (queued) q.heap.update(entry);
  else q.heap.push(entry);
  if (known) *known = {place.cost, slot};  // nothing was added to the table since the look-up
  else q.edges.set(key, {place.cost, slot});
}

namespace {

// The edge out of the queue and its last cost forgotten: it cannot collapse as it is, or one
// end is gone.
void forget(CollapseQueue& q, uint64_t key) {
  EdgeState* known = q.edges.find(key);
  if (!known) return;
  if (known->slot != QuadHeap<HeapEntry>::kAbsent) {
    q.heap.remove(known->slot);
    q.free_slots.push_back(known->slot);
  }
  q.edges.erase(key);
}

}  // namespace

void evaluate_and_push(const Costing& c, CollapseQueue& q, uint32_t a, uint32_t b) {
  Place place;
  if (evaluate(c, a, b, &place)) push(q, c.m, place, a, b);
  else forget(q, edge_key(a, b));
}

void push_edges(const Costing& c, CollapseQueue& q, uint32_t v) {
  neighbours(c.m, v, &q.ring);
  for (uint32_t n : q.ring) evaluate_and_push(c, q, v, n);
}

// The edges around b after `gone` collapsed into it at cost `carried`. One whose kinds stayed and
// that was queued before (as (b, n) or (gone, n)) waits, marked dirty, at the lower of its old
// costs plus `carried`: b now brings the error that collapse added into every later collapse of
// its edges, and at the old cost alone the edge came back to be re-costed too early (on
// BCN_Epileptic each of 7.6k such re-costings came out costlier than its old cost; with `carried`
// the build makes 16.0k costings instead of 18.1k). Waiting longer delays collapses that got
// cheaper: at the higher old cost Fox's 10% figures are 8% worse, and twice `carried` fails the
// corpus gate (robot, holy_grailref). The others (new kinds can lower a cost: a seam broken
// frees a vertex) are costed now.
void recost_after_collapse(const Costing& c, CollapseQueue& q, uint32_t b, uint32_t gone, const std::vector<uint32_t>& ring,
                           const std::vector<uint32_t>& rekinded, bool b_rekinded, double carried) {
  for (uint32_t n : ring) {
    double bound = -1.0;
    for (uint64_t key : {edge_key(b, n), edge_key(gone, n)}) {
      if (const EdgeState* known = q.edges.find(key))
        bound = bound < 0.0 ? known->last_cost : std::min(bound, known->last_cost);
    }
    forget(q, edge_key(gone, n));
    if (std::find(rekinded.begin(), rekinded.end(), n) != rekinded.end()) continue;  // push_edges(n)
    if (b_rekinded) bound = -1.0;
    if (bound >= 0.0) {
      Place p;
      p.cost = bound + carried;
      push(q, c.m, p, b, n, true);
    } else {
      evaluate_and_push(c, q, b, n);
    }
  }
}

// Every edge costed, on every thread (each edge into its own slot), then queued in edge order:
// the queue is the same whatever the thread count.
void push_all_edges(const BuildOptions& opt, int threads, const CollapseMesh& m, PoseQuadrics& pq, CollapseQueue& q) {
  const std::size_t V = m.x.size();
  std::vector<std::pair<uint32_t, uint32_t>> edges;
  std::vector<uint32_t> ns;
  for (uint32_t v = 0; v < V; ++v) {
    if (!m.alive[v] || m.vf[v].empty()) continue;
    neighbours(m, v, &ns);
    for (uint32_t n : ns)
      if (n > v) edges.emplace_back(v, n);
  }
  // Own forms are made lazily; made here first, for the ends of the edges that use them (those
  // whose ends share one skin), so the threads only read them.
  std::vector<uint8_t> wants_own(V);
  for (const auto& [a, b] : edges)
    if (same_skin(m, pq, a, b)) wants_own[a] = wants_own[b] = 1;
  parallel_for(V, threads, [&](std::size_t v, int) {
    if (wants_own[v]) own_form(m, pq, uint32_t(v));
  });
  // The queue never holds more than one entry per edge: sized once, not doubled as it fills.
  q.candidates.reserve(edges.size());
  q.heap.reserve(edges.size());
  q.edges.reserve(edges.size());
  // In blocks, so that the places wait for the queue in a block's worth of memory, not the mesh's.
  constexpr std::size_t kBlock = 8192;
  std::vector<Place> places(std::min(edges.size(), kBlock));
  std::vector<uint8_t> ok(places.size());
  std::vector<EdgeScratch> scratch(threads);
  for (std::size_t first = 0; first < edges.size(); first += kBlock) {
    const std::size_t n = std::min(kBlock, edges.size() - first);
    parallel_for(n, threads, [&](std::size_t i, int worker) {
      const auto [a, b] = edges[first + i];
      ok[i] = evaluate(Costing{opt, m, pq, scratch[worker]}, a, b, &places[i]);
    });
    for (std::size_t i = 0; i < n; ++i)
      if (ok[i]) push(q, m, places[i], edges[first + i].first, edges[first + i].second);
  }
}

bool pop(CollapseQueue& q, const CollapseMesh& m, Candidate* out) {
  while (!q.heap.empty()) {
    const HeapEntry top = q.heap.top();
    const QueuedCandidate e = q.candidates[top.candidate];
    q.heap.pop();
    q.free_slots.push_back(top.candidate);
    q.edges.find(edge_key(e.a, e.b))->slot = QuadHeap<HeapEntry>::kAbsent;  // its last cost stays
    // A collapse re-queues or forgets the edges around it, but an edge it takes away (the other
    // sides of a border triangle) stays queued until it gets here.
    if (!m.alive[e.a] || !m.alive[e.b] || m.version[e.a] != e.va || m.version[e.b] != e.vb) continue;
    out->a = e.a;
    out->b = e.b;
    out->dirty = e.dirty;
    Place& p = out->place;
    p = Place{};
    p.cost = top.cost;
    if (!e.dirty) {  // a dirty one is costed again: its cost was only a bound
      p.x = glm::dvec3(e.x);
      p.t_weight = e.t_weight;
      p.t_attr = attr_t(m, e.a, e.b, p.x);
      p.breaks_seam = e.breaks_seam;
    }
    return true;
  }
  return false;
}

}  // namespace pm::detail
