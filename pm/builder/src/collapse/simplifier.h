// The multi-pose edge-collapse simplifier (simplify() in build_internal.h): plain data below, and
// free functions over it, a file per algorithm:
//   simplify.cpp       the driver: the algorithm from top to bottom
//   topology.cpp       CollapseMesh: connectivity, vertex kinds (manifold, border, seam, locked),
//                      collapse modes
//   pose_quadrics.cpp  PoseQuadrics: every vertex posed, its quadrics in every pose, its own form
//   edge_cost.cpp      the per-edge forms and the candidate search (where the new vertex goes,
//                      with which weights, at what cost) in EdgeScratch
//   legality.cpp       the link condition and no face flipping or turning into a needle in any pose
//   collapse.cpp       one collapse: the recorded error, the wedges, the connectivity update
//   queue.cpp          CollapseQueue: the heap of candidates and lazy re-costing
//   queue_structures.h its containers: an indexed 4-ary heap and an open-addressing edge table
//   pose_store.h       PoseQuadrics' per-vertex, per-pose arrays, which shrink with the mesh
// simplify() owns one of each; a Costing names what costing an edge reads, with the EdgeScratch
// it costs in (one per thread for the first costing of every edge).
//
// Each vertex keeps one quadric per training pose, built from its faces in that pose. Collapsing
// (a, b) into c with bind position x and weights w(t) = (1-t) w_a + t w_b puts c at
// y_p = S_p(w) x in pose p, where S_p(w) = sum_j w_j J_pj is affine in x, so the error over all
// poses is quadratic in x for a fixed t (DESIGN.md, Math). Per edge, three 4x4 forms in bind space
// (build_form, from edge_form.h) give that error for any (x, t) in a few dozen flops, whatever the
// pose count.
//
// Legality: the link condition, no duplicate face, no primitive losing its last faces, and no
// surviving face that flips or becomes a needle in any training pose. Borders and material boundaries only slide along themselves; uv
// seams may be crossed at a penalty (kSeamPenalty).
#pragma once
#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "../build_internal.h"
#include "../edge_form.h"
#include "pose_store.h"
#include "queue_structures.h"

namespace pm::detail {

enum class Kind : uint8_t { kManifold, kBorder, kSeam, kLocked };
enum class Mode : uint8_t { kIllegal, kFree, kFixed, kSegment };

// The mesh as the collapses change it (make_mesh): faces, wedges, and per vertex its bind-space
// data and how it may move.
struct CollapseMesh {
  const Domain* domain = nullptr;  // the input: attribute layout and influence limit
  std::vector<std::array<uint32_t, 3>> fv, fw;  // per face, its vertices and its wedges
  std::vector<uint8_t> face_alive;
  // Live faces of each of the domain's primitives: a collapse may not take a primitive's last
  // ones (a part that vanishes, an eye or a shoulder piece, shows at any distance).
  std::vector<uint32_t> primitive_faces;
  std::vector<FullWedge> wedges;          // the domain's, then those the collapses make
  // Per vertex.
  std::vector<std::vector<uint32_t>> vf;  // its live faces
  std::vector<glm::dvec3> x;              // bind position
  std::vector<JointSet> joints;
  std::vector<WeightSet> weights;
  std::vector<uint8_t> alive;
  std::vector<uint32_t> version;  // bumped when the vertex changes: its queued edges are stale
  // Kinds with uv seams (strict) and without (geometric). A collapse that only the geometric
  // kinds allow breaks a uv seam: it costs a penalty, so such collapses wait until the cheap
  // seam-keeping ones are done.
  std::vector<Kind> kind, gkind;
  std::vector<uint8_t> topo_locked;  // non-manifold, inconsistently oriented or bow-tie
  std::size_t non_manifold_faces = 0;
};

// A vertex's quadric in one pose, in float about the vertex's posed position y (its centre):
// Q(y + d) = d^T A d + 2 g.d + e. About the centre each term is as small as the error it measures
// (g and e are zero until the vertex moves off its planes), so float keeps the relative precision
// of the costs where world coordinates in float would not (posed positions reach metres while
// collapses move micrometres). Half the bytes of a Quadric; costs are summed in double
// (world_quadric).
struct CentredQuadric {
  float a00 = 0, a01 = 0, a02 = 0, a11 = 0, a12 = 0, a22 = 0;
  float g0 = 0, g1 = 0, g2 = 0, e = 0;
  float area = 0;
};

// The training poses and every live vertex in each of them (make_pose_quadrics): q(v)[p], its
// quadric in pose p about y(v)[p], its posed position as float. A collapsed vertex is released.
// A rigid vertex (one joint, weight 1, and so are all its neighbours; the joint's motion is a
// rotation, a translation and a uniform scale in every pose) has no per-pose entries: its
// quadric in pose p is its quadric in bind space carried by that motion (world_quadric), and its
// posed position that of its bind position. About a third of a character like Testwuson's
// vertices; 56 B per pose each otherwise.
struct PoseQuadrics : PoseStore<CentredQuadric, glm::vec3> {
  static constexpr uint16_t kNotRigid = 0xffff;
  const PoseJoints* joints = nullptr;  // per pose, the joints' skinning matrices (P of them)
  const std::vector<glm::dvec3>* bind = nullptr;  // the mesh's bind positions (CollapseMesh::x)
  std::vector<uint16_t> rigid_joint;     // per vertex, the joint carrying it, or kNotRigid (stored)
  std::vector<double> rigid_scale2;      // at p * joints + j: s^2 of joint j's motion in pose p (0: not a similarity)
  std::vector<CentredQuadric> rigid_q;   // per rigid vertex, its quadric in bind space about its bind position
  std::vector<glm::dvec3> morph;  // morph displacement, see simplify(); empty without morph targets
  std::vector<std::array<double, 10>> own_form;  // per vertex, see own_form()
  std::vector<uint8_t> own_form_ready;
};

inline const double kRuleT = std::numeric_limits<double>::quiet_NaN();  // t from the weight rule

struct Place {
  double cost = std::numeric_limits<double>::infinity();
  glm::dvec3 x{0.0};
  double t_attr = 0.0;  // interpolation of uv/normal: where x lies between a and b
  double t_weight = 0.0;
  bool breaks_seam = false;  // legal only with uv seams ignored
};

// What costing one edge needs besides the mesh and its quadrics: one per thread, so edges are
// costed in parallel.
struct EdgeScratch {
  std::vector<Quadric> qsum;  // per pose, the pair's summed quadric (pair_quadrics)
  bool qsum_ready = false;
  // Per vertex and pose, its skinning matrices and its quadric in world coordinates, made when
  // first needed (kept for every vertex they would be the build's largest arrays) and kept for
  // the last vertex of each of kSlots slots (by index; at its version): the edges around one
  // vertex are costed one after another, and a collapse's neighbours come again and again.
  static constexpr uint32_t kSlots = 64;
  struct VertexSlot {
    uint32_t vertex = ~0u, version = 0;
    bool has_skins = false, has_quadrics = false;
    std::vector<Affine> skins;
    std::vector<Quadric> quadrics;
  };
  std::array<VertexSlot, kSlots + 1> slots;  // the last: b's when it shares a's slot
  const Affine* skin_a = nullptr;
  const Affine* skin_b = nullptr;
  bool pair_exact = true;     // the pair's union of influences fits the output limit
  bool same_skin = false;     // the endpoints have the same joints and weights
  // The pair's error over all poses as one quadric form in [x;1] for each t (sum combine):
  // E(x, t) = [x;1]^T (K0 + t K1 + t^2 K2) [x;1], exact while no influence is pruned. Entries
  // 00 01 02 03 11 12 13 22 23 33 of symmetric 4x4 matrices.
  bool use_form = false;
  bool form_ready = false;  // k0/k1/k2 hold the current pair's form
  double k0[10], k1[10], k2[10];
};

// What costing an edge reads, and the scratch it costs in.
struct Costing {
  const BuildOptions& opt;
  const CollapseMesh& m;
  PoseQuadrics& pq;  // own forms are made when first asked for
  EdgeScratch& sc;
};

// A queued collapse of (a, b) as pop() gives it back.
struct Candidate {
  Place place;  // kept so the winner is not evaluated twice
  uint32_t a, b;
  bool dirty;  // costed before a neighbouring collapse: evaluate again when it reaches the top
};

// What the queue keeps of a Candidate, in a side array so the heap moves 24-byte entries only.
// 40 bytes (the array is the queue's size, ~10^5): the cost is the heap entry's, x is a float
// already (to_stored), and t_attr follows from x while a and b are unchanged (va, vb).
struct QueuedCandidate {
  glm::vec3 x;
  uint32_t a;
  double t_weight;
  uint32_t b, va, vb;
  bool breaks_seam, dirty;
};
static_assert(sizeof(QueuedCandidate) == 40);

// Min-heap on cost. Equal costs (flat regions, where every cost is zero) go shortest edge first,
// then the latest first: collapses then spread over the region instead of one vertex eating its
// ever-growing fan (quadratic), and the triangles that are left stay well shaped. (Of the orders
// tried, this one keeps every figure of docs/compare.md within 1%; first-come moves hand's by 1.6%.)
struct HeapEntry {
  double cost;
  float length2;       // squared bind length: among equal costs the shortest edge goes first
  uint32_t candidate;  // slot in the side array (slots are reused once out of the heap)
  uint64_t order;      // push count: among equal costs and lengths the latest goes first
  bool operator<(const HeapEntry& o) const {
    if (cost != o.cost) return cost > o.cost;
    if (length2 != o.length2) return length2 > o.length2;
    return order < o.order;
  }
};

// Per queued or once queued edge: the cost it was last queued at, and its slot while queued.
// After a collapse next to it, the edge waits in the queue at that cost (about a lower bound:
// quadrics only grow) and is costed again only if it gets to the top, instead of at once (many
// are touched again before they get there).
struct EdgeState {
  double last_cost = 0.0;
  uint32_t slot = QuadHeap<HeapEntry>::kAbsent;
};

// One entry per edge: re-queueing an edge replaces its entry, so the heap holds no stale ones.
struct CollapseQueue {
  QuadHeap<HeapEntry> heap;
  std::vector<QueuedCandidate> candidates;
  std::vector<uint32_t> free_slots;  // slots of entries no longer queued
  uint64_t pushes = 0;
  EdgeMap<EdgeState> edges;
  std::vector<uint32_t> ring;  // scratch: the neighbours push_edges and recost_after_collapse go through
};

// Retired wedge -> its replacement. One collapse retires the few wedges of its two vertices: a
// flat list, searched in order (collapse.cpp).
using WedgeMap = std::vector<std::pair<uint32_t, uint32_t>>;

// Scratch of legal() and collapse(), reused from one collapse to the next.
struct CollapseScratch {
  std::vector<uint32_t> faces, na, nb, ring;  // ring: the kept vertex's neighbours after a collapse
  std::vector<glm::dvec3> yc;  // the new vertex in every pose, from legal() for collapse()
  std::vector<uint32_t> rigid_vertices;  // legal(): the rigid vertices around the pair, posed
  std::vector<glm::vec3> rigid_posed;    // in every pose (P each, in rigid_vertices' order)
  std::vector<Quadric> qsum;   // the new vertex's quadric in every pose (collapse.cpp)
  WedgeMap replaced;
};

inline uint64_t edge_key(uint32_t a, uint32_t b) { return (uint64_t(std::min(a, b)) << 32) | std::max(a, b); }

// topology.cpp
// The domain's mesh, every vertex alive; Failure when a weight names a joint the skin lacks.
// Takes the domain's positions, influences, wedges and faces (see simplify()).
CollapseMesh make_mesh(Domain& d, const PoseJoints& poses);
// Every vertex's kinds; non-manifold, inconsistently oriented and bow-tie vertices locked for good.
void classify(CollapseMesh& m);
// How (a, b) may collapse under the strict (uv) or geometric kinds; kFixed: into *fixed.
Mode mode(const CollapseMesh& m, uint32_t a, uint32_t b, uint32_t* fixed, bool uv);
// Classifies b's neighbours (`ring`) and then the kept vertex b again after a collapse into b.
// Neighbours whose kind changed go into `rekinded`; returns whether b's did.
bool reclassify_around(CollapseMesh& m, uint32_t b, const std::vector<uint32_t>& ring, std::vector<uint32_t>* rekinded);
void edge_faces(const CollapseMesh& m, uint32_t a, uint32_t b, std::vector<uint32_t>* out);
void neighbours(const CollapseMesh& m, uint32_t v, std::vector<uint32_t>* out);  // sorted, unique

// A discontinuity across which a vertex may not move freely: another primitive (material)
// always, another uv chart or any other attribute seam (attribute_seam) in strict mode
// (uv = true). Normals alone may differ across an edge (flat shading, creases) without
// constraining it.
inline bool seam_between(const CollapseMesh& m, uint32_t w1, uint32_t w2, bool uv) {
  const std::vector<FullWedge>& wedges = m.wedges;
  return w1 != w2 && (wedges[w1].primitive != wedges[w2].primitive ||
                      (uv && (wedges[w1].uv != wedges[w2].uv ||
                              attribute_seam(m.domain->attributes, wedges[w1].attrs, wedges[w2].attrs))));
}

// pose_quadrics.cpp
// Every vertex posed in every pose, with its quadrics there (face planes, border planes).
PoseQuadrics make_pose_quadrics(const CollapseMesh& m, const PoseJoints& poses, const std::vector<glm::dvec3>& morph,
                                int threads);
// S_p(w) = sum_k w_k J_p,j_k, pose p's skinning matrix for joints j and weights w.
Affine skin_matrix(const CollapseMesh& m, const PoseQuadrics& pq, int p, const JointSet& j, const WeightSet& w);
// skin_matrix applied after a morph displacement: S [x + d; 1]. d = (1-t) of a + t of b in pose p.
Affine morphed(const PoseQuadrics& pq, Affine s, uint32_t a, uint32_t b, double t, int p);
// Vertex v's skinning matrix in pose p (its weights, then its morph offset).
inline Affine vertex_skin(const CollapseMesh& m, const PoseQuadrics& pq, uint32_t v, int p) {
  return pq.morph.empty() ? skin_matrix(m, pq, p, m.joints[v], m.weights[v])
                          : morphed(pq, skin_matrix(m, pq, p, m.joints[v], m.weights[v]), v, v, 0.0, p);
}
// Whether a and b have the same skinning matrix in every pose: the same joints and weights and,
// with morph targets (which the matrices also carry), the same offsets. Such a pair's form is
// the sum of its ends' own forms.
inline bool same_skin(const CollapseMesh& m, const PoseQuadrics& pq, uint32_t a, uint32_t b) {
  const std::vector<glm::dvec3>& morph = pq.morph;
  const std::size_t P = std::size_t(pq.P);
  return m.joints[a] == m.joints[b] && m.weights[a] == m.weights[b] &&
         (morph.empty() || std::equal(morph.begin() + a * P, morph.begin() + (a + 1) * P, morph.begin() + b * P));
}
// sum_p T_v^T Q_v T_v: the vertex's own error in bind space, made when first asked for.
const std::array<double, 10>& own_form(const CollapseMesh& m, PoseQuadrics& pq, uint32_t v);
// A quadric stored about c (a CentredQuadric, or its terms in double) in world coordinates, in
// double. With y = c + d: A as stored, b = g - A c, and the constant e - 2 g.c + c^T A c = e - c.(g + b).
// Always inlined: called with a struct of terms, world_quadric ran 12% more instructions.
template <class Centred>
[[gnu::always_inline]] inline Quadric uncentred(const Centred& s, const glm::dvec3& c) {
  Quadric q;
  q.a00 = s.a00, q.a01 = s.a01, q.a02 = s.a02, q.a11 = s.a11, q.a12 = s.a12, q.a22 = s.a22;
  q.b0 = s.g0 - (q.a00 * c.x + q.a01 * c.y + q.a02 * c.z);
  q.b1 = s.g1 - (q.a01 * c.x + q.a11 * c.y + q.a12 * c.z);
  q.b2 = s.g2 - (q.a02 * c.x + q.a12 * c.y + q.a22 * c.z);
  q.c = s.e - (c.x * (s.g0 + q.b0) + c.y * (s.g1 + q.b1) + c.z * (s.g2 + q.b2));
  q.area = s.area;
  return q;
}
// Vertex v's posed position in pose p.
inline glm::dvec3 posed(const PoseQuadrics& pq, uint32_t v, int p) {
  if (pq.stored(v)) return pq.y(v)[p];
  return apply((*pq.joints)[p][pq.rigid_joint[v]], (*pq.bind)[v]);
}
// s^2 of rigid vertex v's joint in pose p.
inline double rigid_scale2(const PoseQuadrics& pq, uint32_t v, int p) {
  return pq.rigid_scale2[std::size_t(p) * (*pq.joints)[p].size() + pq.rigid_joint[v]];
}
// Vertex v's quadric in pose p in world coordinates, in double. A rigid vertex's is its bind
// quadric moved by its joint, T = s R: distances grow by s and areas by s^2, so about the moved
// centre A' = T A T^T, g' = s^2 T g, e' = s^4 e and the area s^2 times.
inline Quadric world_quadric(const PoseQuadrics& pq, uint32_t v, int p) {
  if (pq.stored(v)) return uncentred(pq.q(v)[p], pq.y(v)[p]);
  const Affine& t = (*pq.joints)[p][pq.rigid_joint[v]];
  const double s2 = rigid_scale2(pq, v, p);
  const CentredQuadric& s = pq.rigid_q[v];
  const double R[3][3] = {{t.m[0], t.m[1], t.m[2]}, {t.m[4], t.m[5], t.m[6]}, {t.m[8], t.m[9], t.m[10]}};
  const double A[3][3] = {{s.a00, s.a01, s.a02}, {s.a01, s.a11, s.a12}, {s.a02, s.a12, s.a22}};
  double RA[3][3];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) RA[r][c] = R[r][0] * A[0][c] + R[r][1] * A[1][c] + R[r][2] * A[2][c];
  auto rart = [&](int r, int c) { return RA[r][0] * R[c][0] + RA[r][1] * R[c][1] + RA[r][2] * R[c][2]; };
  auto rg = [&](int r) { return s2 * (R[r][0] * s.g0 + R[r][1] * s.g1 + R[r][2] * s.g2); };
  struct {
    double a00, a01, a02, a11, a12, a22, g0, g1, g2, e, area;
  } moved{rart(0, 0), rart(0, 1), rart(0, 2), rart(1, 1), rart(1, 2), rart(2, 2), rg(0), rg(1), rg(2), s2 * s2 * s.e, s2 * s.area};
  return uncentred(moved, glm::vec3(apply(t, (*pq.bind)[v])));  // the centre as float, like a stored vertex's
}
// Vertex v's error at its own place in pose p (the constant of its centred quadric).
inline double own_error(const PoseQuadrics& pq, uint32_t v, int p) {
  if (pq.stored(v)) return pq.q(v)[p].e;
  const double s2 = rigid_scale2(pq, v, p);
  return s2 * s2 * pq.rigid_q[v].e;
}
// Whether weights w give joint `joint` alone (largest first, as blend_weights leaves them).
inline bool only_joint(const JointSet& j, const WeightSet& w, uint16_t joint) {
  return w[0] == 1.0f && w[1] == 0.0f && j[0] == joint;
}
// q stored about `centre` (see CentredQuadric).
CentredQuadric centred(const Quadric& q, const glm::vec3& centre);

// edge_cost.cpp
void blend_weights(const CollapseMesh& m, uint32_t a, uint32_t b, double t, JointSet* j, WeightSet* w, bool* exact);
// Where x lies between a and b, for the attributes.
double attr_t(const CollapseMesh& m, uint32_t a, uint32_t b, const glm::dvec3& x);
// The best placement of collapsing (a, b), false when no collapse of it is allowed.
bool evaluate(const Costing& c, uint32_t a, uint32_t b, Place* best);
// Starts costing (a, b): its influence flags in the scratch.
void begin_pair(const Costing& c, uint32_t a, uint32_t b);
// The pair's summed quadric in every pose into the scratch, if not there yet; needs begin_pair.
void pair_quadrics(const Costing& c, uint32_t a, uint32_t b);
double seam_penalty(const Costing& c, uint32_t a, uint32_t b);
// The exact cost of the new vertex at x, into *best if lower; needs begin_pair.
void try_point(const Costing& c, uint32_t a, uint32_t b, const glm::dvec3& x, Place* best, double tw = kRuleT);

// legality.cpp
// Whether a may collapse into b at place with weights (j, w); leaves the new vertex's poses in s.yc.
bool legal(const CollapseMesh& m, const PoseQuadrics& pq, CollapseScratch& s, uint32_t a, uint32_t b,
           const Place& place, const JointSet& j, const WeightSet& w);
bool legal_alternative(const Costing& c, CollapseScratch& s, uint32_t a, uint32_t b, const Place& refused, Place* out);

// collapse.cpp
// Collapses a into b (legal() passed just before) and returns the record of it.
Ecol collapse(CollapseMesh& m, PoseQuadrics& pq, CollapseScratch& s, uint32_t a, uint32_t b, const Place& place,
              const JointSet& j, const WeightSet& w);

// queue.cpp
void clear(CollapseQueue& q);
void push(CollapseQueue& q, const CollapseMesh& m, const Place& place, uint32_t a, uint32_t b, bool dirty = false);
// Costs (a, b) now and queues it, or forgets it where it may not collapse.
void evaluate_and_push(const Costing& c, CollapseQueue& q, uint32_t a, uint32_t b);
void push_edges(const Costing& c, CollapseQueue& q, uint32_t v);  // the edges around v, costed now
void push_all_edges(const BuildOptions& opt, int threads, const CollapseMesh& m, PoseQuadrics& pq, CollapseQueue& q);
// The edges from b to its neighbours `ring` after `gone` collapsed into b at cost `carried`.
void recost_after_collapse(const Costing& c, CollapseQueue& q, uint32_t b, uint32_t gone, const std::vector<uint32_t>& ring,
                           const std::vector<uint32_t>& rekinded, bool b_rekinded, double carried);
// The top candidate whose endpoints are as they were when it was queued; false when none is left.
bool pop(CollapseQueue& q, const CollapseMesh& m, Candidate* out);

}  // namespace pm::detail
