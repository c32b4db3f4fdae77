// The multi-pose edge-collapse simplifier (simplify() in build_internal.h), in pieces:
//   topology.cpp   connectivity, vertex kinds (manifold, border, seam, locked), collapse modes
//   edge_cost.cpp  per-pose quadrics, per-edge forms and the candidate search (where the new
//                  vertex goes, with which weights, at what cost)
//   legality.cpp   the link condition and no face flipping or turning into a needle in any pose
//   collapse.cpp   one collapse: the recorded error, the wedges, the connectivity update
//   queue.cpp      the queue, lazy re-costing and the passes (run)
//
// Each vertex keeps one quadric per training pose, built from its faces in that pose. Collapsing
// (a, b) into c with bind position x and weights w(t) = (1-t) w_a + t w_b puts c at
// y_p = S_p(w) x in pose p, where S_p(w) = sum_j w_j J_pj is affine in x, so the error over all
// poses is quadratic in x for a fixed t (DESIGN.md, Math). Per edge, three 4x4 forms in bind space
// (build_form, from edge_form.h) give that error for any (x, t) in a few dozen flops, whatever the
// pose count.
//
// Legality: the link condition, no duplicate face, and no surviving face that flips or becomes a
// needle in any training pose. Borders and material boundaries only slide along themselves; uv
// seams may be crossed at a penalty (kSeamPenalty).
#pragma once
#include <array>
#include <cstdint>
#include <limits>
#include <queue>
#include <unordered_map>
#include <utility>
#include <vector>

#include "../build_internal.h"
#include "../parallel.h"

namespace pm::detail {

enum class Kind : uint8_t { kManifold, kBorder, kSeam, kLocked };
enum class Mode : uint8_t { kIllegal, kFree, kFixed, kSegment };

inline const double kRuleT = std::numeric_limits<double>::quiet_NaN();  // t from the weight rule

struct Place {
  double cost = std::numeric_limits<double>::infinity();
  glm::dvec3 x{0.0};
  double t_attr = 0.0;  // interpolation of uv/normal: where x lies between a and b
  double t_weight = 0.0;
  bool breaks_seam = false;  // legal only with uv seams ignored
};

// Candidates live in a side array so the heap moves 24-byte entries only.
struct Candidate {
  Place place;  // kept so the winner is not evaluated twice
  uint32_t a, b, va, vb;
  bool dirty;  // costed before a neighbouring collapse: evaluate again when it reaches the top
};
// What costing one edge needs besides the mesh: one per thread, so edges are costed in parallel.
struct EdgeScratch {
  std::vector<Quadric> qsum;  // per pose, the pair's summed quadric
  // Per pose, the endpoints' skinning matrices, made from the joints when first needed (kept per
  // vertex and pose they would be the build's largest array) and kept while the same vertex, at
  // the same version, comes again (the edges around one vertex are costed one after another).
  std::vector<Affine> skin_a, skin_b;
  uint32_t skin_a_of = ~0u, skin_b_of = ~0u, skin_a_version = 0, skin_b_version = 0;
  bool pair_exact = true;     // the pair's union of influences fits the output limit
  bool same_skin = false;     // the endpoints have the same joints and weights
  // The pair's error over all poses as one quadric form in [x;1] for each t (sum combine):
  // E(x, t) = [x;1]^T (K0 + t K1 + t^2 K2) [x;1], exact while no influence is pruned. Entries
  // 00 01 02 03 11 12 13 22 23 33 of symmetric 4x4 matrices.
  bool use_form = false;
  bool form_ready = false;  // k0/k1/k2 hold the current pair's form
  double k0[10], k1[10], k2[10];
};

// Min-heap on cost. Equal costs (flat regions, where every cost is zero) go shortest edge first,
// then the latest first: collapses then spread over the region instead of one vertex eating its
// ever-growing fan (quadratic), and the triangles that are left stay well shaped. (Of the orders
// tried, this one keeps every figure of docs/compare.md within 1%; first-come moves hand's by 1.6%.)
struct HeapEntry {
  double cost;
  float length2;       // squared bind length: among equal costs the shortest edge goes first
  uint32_t candidate;  // slot in the side array (slots are reused once popped)
  uint64_t order;      // push count: among equal costs and lengths the latest goes first
  bool operator<(const HeapEntry& o) const {
    if (cost != o.cost) return cost > o.cost;
    if (length2 != o.length2) return length2 > o.length2;
    return order < o.order;
  }
};
inline uint64_t edge_key(uint32_t a, uint32_t b) { return (uint64_t(std::min(a, b)) << 32) | std::max(a, b); }

class Simplifier {
 public:
  Simplifier(const Domain& d, const PoseJoints& poses, const BuildOptions& options, const std::vector<glm::dvec3>& morph)
      : d_(d), poses_(poses), opt_(options), P_(int(poses.size())), threads_(thread_count(options.threads)), morph_(morph) {}

  Simplified run();

 private:
  // topology.cpp: connectivity and the kinds of vertices.
  void init_mesh();
  void classify();
  std::pair<Kind, Kind> classify_vertex(uint32_t v) const;
  Mode mode(uint32_t a, uint32_t b, uint32_t* fixed, bool uv) const;
  void edge_faces(uint32_t a, uint32_t b, std::vector<uint32_t>* out) const;
  void neighbours(uint32_t v, std::vector<uint32_t>* out) const;

  // edge_cost.cpp: quadrics, skins, forms and the candidate search.
  void init_quadrics();
  Affine skin_matrix(int p, const JointSet& j, const WeightSet& w) const;
  // skin_matrix applied after a morph displacement: S [x + d; 1]. d = (1-t) of a + t of b in pose p.
  Affine morphed(Affine s, uint32_t a, uint32_t b, double t, int p) const;
  // Vertex v's skinning matrix in pose p (its weights, then its morph offset).
  Affine vertex_skin(uint32_t v, int p) const {
    return morph_.empty() ? skin_matrix(p, joints_[v], weights_[v]) : morphed(skin_matrix(p, joints_[v], weights_[v]), v, v, 0.0, p);
  }
  void blend_weights(uint32_t a, uint32_t b, double t, JointSet* j, WeightSet* w, bool* exact) const;
  double weight_t(uint32_t a, uint32_t b, const glm::dvec3& x) const;
  double weight_t(uint32_t a, uint32_t b, const glm::dvec3& x, WeightRule rule) const;
  double attr_t(uint32_t a, uint32_t b, const glm::dvec3& x) const;
  bool evaluate(EdgeScratch& sc, uint32_t a, uint32_t b, Place* best);
  void pair_quadrics(EdgeScratch& sc, uint32_t a, uint32_t b) const;
  void pair_skins(EdgeScratch& sc, uint32_t a, uint32_t b) const;
  void place(EdgeScratch& sc, uint32_t a, uint32_t b, Mode m, uint32_t fixed, Place* best);
  void try_point(EdgeScratch& sc, uint32_t a, uint32_t b, const glm::dvec3& x, Place* best, double tw = kRuleT);
  void probe(EdgeScratch& sc, uint32_t a, uint32_t b, const glm::dvec3& x, Place* best, double tw = kRuleT);
  void build_form(EdgeScratch& sc, uint32_t a, uint32_t b);
  const std::array<double, 10>& own_form(uint32_t v);
  bool solve_joint(EdgeScratch& sc, uint32_t a, uint32_t b, double t, glm::dvec3* x) const;
  void solve_per_pose(EdgeScratch& sc, uint32_t a, uint32_t b, Place* best);
  void search_segment(EdgeScratch& sc, uint32_t a, uint32_t b, Place* best);
  double seam_penalty(EdgeScratch& sc, uint32_t a, uint32_t b) const;

  // legality.cpp
  bool legal(uint32_t a, uint32_t b, const Place& place, const JointSet& j, const WeightSet& w);
  bool legal_alternative(EdgeScratch& sc, uint32_t a, uint32_t b, const Place& refused, Place* out);

  // collapse.cpp
  void collapse(uint32_t a, uint32_t b, const Place& place, const JointSet& j, const WeightSet& w);

  // queue.cpp
  void push_edges(uint32_t v);
  void push_all_edges();
  void recost_after_collapse(uint32_t b, uint32_t gone);
  void push(const Place& place, uint32_t a, uint32_t b, bool dirty = false) {
    const Candidate c{place, a, b, version_[a], version_[b], dirty};
    uint32_t slot;
    if (free_slots_.empty()) {
      slot = uint32_t(candidates_.size());
      candidates_.push_back(c);
    } else {
      slot = free_slots_.back();
      free_slots_.pop_back();
      candidates_[slot] = c;
    }
    const glm::dvec3 e = x_[b] - x_[a];
    heap_.push({place.cost, float(glm::dot(e, e)), slot, pushes_++});
    last_cost_[edge_key(a, b)] = place.cost;
  }
  void evaluate_and_push(uint32_t a, uint32_t b) {
    Place place;
    if (evaluate(sc_, a, b, &place)) push(place, a, b);
    else last_cost_.erase(edge_key(a, b));
  }

  // A discontinuity across which a vertex may not move freely: another primitive (material)
  // always, another uv chart or any other attribute seam (attribute_seam) in strict mode
  // (uv = true). Normals alone may differ across an edge (flat shading, creases) without
  // constraining it.
  bool seam_between(uint32_t w1, uint32_t w2, bool uv) const {
    return w1 != w2 && (wedges_[w1].primitive != wedges_[w2].primitive ||
                        (uv && (wedges_[w1].uv != wedges_[w2].uv ||
                                attribute_seam(d_.attributes, wedges_[w1].attrs, wedges_[w2].attrs))));
  }

  const Domain& d_;
  const PoseJoints& poses_;
  const BuildOptions& opt_;
  int P_;
  int threads_;
  std::vector<glm::dvec3> morph_;  // vertex * P + p, see simplify(); empty without morph targets

  std::vector<std::array<uint32_t, 3>> fv_, fw_;
  std::vector<uint8_t> face_alive_;
  std::vector<std::vector<uint32_t>> vf_;
  // Kinds with uv seams (strict) and without (geometric). A collapse that only the geometric
  // kinds allow breaks a uv seam: it costs a penalty, so such collapses wait until the cheap
  // seam-keeping ones are done.
  std::vector<Kind> kind_, gkind_;
  std::vector<uint8_t> topo_locked_;  // non-manifold, inconsistently oriented or bow-tie
  std::vector<uint32_t> version_;
  std::vector<uint8_t> alive_;
  std::vector<glm::dvec3> x_;
  std::vector<JointSet> joints_;
  std::vector<WeightSet> weights_;
  std::vector<Quadric> q_;       // vertex * P + p
  std::vector<glm::dvec3> y_;    // vertex * P + p: posed position
  std::vector<FullWedge> wedges_;
  std::vector<uint32_t> wedge_vertex_;
  std::priority_queue<HeapEntry> heap_;
  std::vector<Candidate> candidates_;
  std::vector<uint32_t> free_slots_;  // popped candidates' slots: the array stays the heap's size
  uint64_t pushes_ = 0;
  // Per edge, the cost it was last queued at: after a collapse next to it, the edge waits in the
  // queue at that cost (about a lower bound: quadrics only grow) and is costed again only if it
  // gets to the top, instead of at once (many are touched again before they get there).
  std::unordered_map<uint64_t, double> last_cost_;
  bool b_rekinded_ = false;  // the last collapse changed the kind of the vertex it kept
  EdgeScratch sc_;  // for the costing done between collapses
  std::vector<std::array<double, 10>> own_form_;  // per vertex, see own_form()
  std::vector<uint8_t> own_form_ready_;
  std::vector<Ecol> ecols_;
  std::size_t non_manifold_faces_ = 0;

  // scratch
  std::vector<uint32_t> tmp_faces_, tmp_verts_, na_, nb_;
  std::vector<uint32_t> rekinded_;  // neighbours whose kind the last collapse changed
  std::vector<uint32_t> ring_;      // the neighbours push_edges and recost_after_collapse go through
  std::vector<glm::dvec3> yc_;  // the new vertex in every pose, from legal() for collapse()
};

}  // namespace pm::detail
