// One collapse: its recorded error, the wedges it merges or copies and the connectivity update
// (the kinds around the kept vertex then: reclassify_around in topology.cpp; see simplifier.h).
#include <algorithm>
#include <cmath>

#include "simplifier.h"

namespace pm::detail {

namespace {

// Wedge w's replacement in `map`, or null.
const uint32_t* replacement(const WedgeMap& map, uint32_t w) {
  for (const auto& [from, to] : map)
    if (from == w) return &to;
  return nullptr;
}

void replace(WedgeMap& map, uint32_t from, uint32_t to) {
  for (auto& entry : map)
    if (entry.first == from) {
      entry.second = to;
      return;
    }
  map.emplace_back(from, to);
}

// Recorded error: the worst pose's mean squared distance to the planes, as a distance.
// Recorded cost: how much the collapse adds to the mesh's squared error, the new vertex's
// quadrics at its poses less the endpoints' at theirs, mean over the poses.
// Leaves the pair's summed quadrics in `sum`, the new vertex's (move_vertex).
void record_error(const PoseQuadrics& pq, const std::vector<glm::dvec3>& yc, uint32_t a, uint32_t b, Ecol* ecol,
                  std::vector<Quadric>* sum) {
  const int P = pq.P;
  double worst = 0.0, added = 0.0;
  sum->resize(P);
  for (int p = 0; p < P; ++p) {
    Quadric& q = (*sum)[p];
    q = world_quadric(pq, a, p);
    q.add(world_quadric(pq, b, p));
    const double e = q.eval(yc[p]);
    if (q.area > 0.0) worst = std::max(worst, std::max(0.0, e) / q.area);
    added += e - own_error(pq, a, p) - own_error(pq, b, p);  // each vertex's error at its own place
  }
  ecol->error = float(std::sqrt(worst));
  ecol->cost = added / P;
}

// The vertex a and b become: what its wedges carry.
struct NewVertex {
  glm::vec3 x;  // bind position, as the stream stores it
  const JointSet& joints;
  const WeightSet& weights;
  double t_attr;  // where x lies between a and b
};

// The wedges of a and b that the collapse retires, each with its replacement, into s.replaced.
// Needs s.faces: the faces on ab.
void replace_wedges(CollapseMesh& m, CollapseScratch& s, uint32_t a, uint32_t b, const NewVertex& c) {
  const bool moved = glm::dvec3(c.x) != m.x[b] || c.joints != m.joints[b] || c.weights != m.weights[b];
  auto new_wedge = [&](const FullWedge& like) {
    FullWedge o = like;
    o.position = c.x;
    o.joints = c.joints;
    o.weights = c.weights;
    m.wedges.push_back(o);
    return uint32_t(m.wedges.size() - 1);
  };
  WedgeMap& map = s.replaced;
  map.clear();
  for (uint32_t f : s.faces) {
    uint32_t wa = ~0u, wb = ~0u;
    for (int k = 0; k < 3; ++k) {
      if (m.fv[f][k] == a) wa = m.fw[f][k];
      if (m.fv[f][k] == b) wb = m.fw[f][k];
    }
    if (replacement(map, wa) && replacement(map, wb)) continue;
    // Wedge creation: the pair's corners on this face merge into one wedge, attributes lerped
    // with t (where x lies between a and b); new_wedge() above gives it the new position and skin.
    const FullWedge& A = m.wedges[wa];
    const FullWedge& B = m.wedges[wb];
    float t = float(c.t_attr);
    FullWedge mixed = B;
    mixed.normal = glm::mix(A.normal, B.normal, t);
    float len = glm::length(mixed.normal);
    mixed.normal = len > 0.0f ? mixed.normal / len : B.normal;
    mixed.uv = glm::mix(A.uv, B.uv, t);
    const AttributeLayout& layout = m.domain->attributes;
    if (!layout.empty()) mixed.attrs = mix_attributes(layout, A.attrs, B.attrs, t, mixed.normal);
    uint32_t w;
    if (!moved && mixed.normal == B.normal && mixed.uv == B.uv && mixed.attrs == B.attrs)
      w = wb;  // b stays exactly as it was: keep its wedge
    else
      w = new_wedge(mixed);
    replace(map, wa, w);
    if (w != wb) replace(map, wb, w);
  }
  // Wedges of a or b away from the edge's faces: copied if the vertex moved.
  for (uint32_t v : {a, b})
    for (uint32_t f : m.vf[v])
      for (int k = 0; k < 3; ++k) {
        uint32_t wk = m.fw[f][k];
        if (m.fv[f][k] != v || replacement(map, wk)) continue;
        if (v == a || moved) map.emplace_back(wk, new_wedge(m.wedges[wk]));
      }
}

// The faces on ab die; the others of a and b move their corners onto b and to the replacement
// wedges (recorded in edits); b takes a's faces.
void rewire_faces(CollapseMesh& m, const CollapseScratch& s, uint32_t a, uint32_t b, std::vector<CornerEdit>* edits) {
  for (uint32_t f : s.faces) {
    m.face_alive[f] = 0;
    --m.primitive_faces[m.wedges[m.fw[f][0]].primitive];
  }
  for (uint32_t v : {a, b})
    for (uint32_t f : m.vf[v]) {
      if (!m.face_alive[f]) continue;
      for (int k = 0; k < 3; ++k) {
        if (m.fv[f][k] != a && m.fv[f][k] != b) continue;
        const uint32_t* to = replacement(s.replaced, m.fw[f][k]);
        m.fv[f][k] = b;
        if (!to) continue;
        edits->push_back({f, uint32_t(k), m.fw[f][k], *to});
        m.fw[f][k] = *to;
      }
    }

  // Connectivity: b takes a's faces; the removed faces leave every list.
  for (uint32_t f : s.faces)
    for (int k = 0; k < 3; ++k) {
      std::vector<uint32_t>& l = m.vf[m.fv[f][k]];
      l.erase(std::remove(l.begin(), l.end(), f), l.end());
    }
  // What a and b shared were the removed faces: b's list just takes a's.
  std::vector<uint32_t>& la = m.vf[a];
  m.vf[b].insert(m.vf[b].end(), la.begin(), la.end());
  la.clear();
}

// Parents for geomorphs must be wedges the coarser mesh draws. A replacement no surviving face
// uses (its pair's faces were all removed, as with flat shading) gives way to a wedge of the
// new vertex that is drawn; an apex wedge that only a removed face used leaves without moving,
// and its parent is a drawn wedge of the same vertex. The same primitive's is preferred. Where
// the vertex keeps no face (a small closed piece collapsed away) the wedge is its own parent:
// the piece appears without a blend. After rewire_faces.
void find_parents(const CollapseMesh& m, const CollapseScratch& s, uint32_t a, uint32_t b,
                  std::vector<std::pair<uint32_t, uint32_t>>* parents) {
  auto drawn_at = [&](uint32_t v, uint32_t like, bool* used) {
    uint32_t sub = ~0u;
    *used = false;
    const uint16_t primitive = m.wedges[like].primitive;
    for (uint32_t g : m.vf[v])
      for (int k = 0; k < 3; ++k) {
        if (m.fv[g][k] != v) continue;
        const uint32_t w = m.fw[g][k];
        *used = *used || w == like;
        if (sub == ~0u || (m.wedges[w].primitive == primitive && m.wedges[sub].primitive != primitive))
          sub = w;
      }
    return sub;
  };
  for (auto& [from, to] : s.replaced) {
    bool used;
    uint32_t sub = drawn_at(b, to, &used);
    parents->emplace_back(from, used ? to : sub != ~0u ? sub : from);
  }
  for (uint32_t f : s.faces)
    for (int k = 0; k < 3; ++k) {
      const uint32_t wo = m.fw[f][k];
      if (replacement(s.replaced, wo)) continue;
      const uint32_t o = m.fv[f][k] == a ? b : m.fv[f][k];  // a's corners now sit on b
      bool used;
      uint32_t sub = drawn_at(o, wo, &used);
      if (!used) parents->emplace_back(wo, sub != ~0u ? sub : wo);
    }
  std::sort(parents->begin(), parents->end());
  parents->erase(std::unique(parents->begin(), parents->end()), parents->end());
}

// b becomes the new vertex (its poses from legal(), in yc; its quadrics the pair's, in sum); a dies.
void move_vertex(CollapseMesh& m, PoseQuadrics& pq, const std::vector<glm::dvec3>& yc, const std::vector<Quadric>& sum,
                 uint32_t a, uint32_t b, const NewVertex& c) {
  const int P = pq.P;
  // Two rigid vertices of one joint make a rigid one (its weights are that joint's alone again):
  // its bind quadric is theirs summed. Otherwise it is stored in every pose.
  const bool rigid = !pq.stored(a) && !pq.stored(b) && pq.rigid_joint[a] == pq.rigid_joint[b] &&
                     only_joint(c.joints, c.weights, pq.rigid_joint[b]);
  if (rigid) {
    Quadric q = uncentred(pq.rigid_q[a], m.x[a]);
    q.add(uncentred(pq.rigid_q[b], m.x[b]));
    pq.rigid_q[b] = centred(q, c.x);
  } else if (!pq.stored(b)) {
    pq.acquire(b);
    pq.rigid_joint[b] = PoseQuadrics::kNotRigid;
  }
  m.x[b] = glm::dvec3(c.x);
  m.joints[b] = c.joints;
  m.weights[b] = c.weights;
  for (int p = 0; p < P && !rigid; ++p) {
    std::vector<glm::dvec3>& morph = pq.morph;
    if (!morph.empty()) morph[b * P + p] = (1.0 - c.t_attr) * morph[a * P + p] + c.t_attr * morph[b * P + p];
    pq.y(b)[p] = glm::vec3(yc[p]);
    pq.q(b)[p] = centred(sum[p], pq.y(b)[p]);
  }
  pq.own_form_ready[b] = 0;
  m.alive[a] = 0;
  pq.release(a);
  ++m.version[b];
  ++m.version[a];
}

}  // namespace

// Precondition: legal(m, pq, s, a, b, place, j, w) just passed (it leaves the pair's faces in
// s.faces and the new vertex's poses in s.yc); j, w: the new vertex's weights, blended at place.t_weight.
Ecol collapse(CollapseMesh& m, PoseQuadrics& pq, CollapseScratch& s, uint32_t a, uint32_t b, const Place& place,
              const JointSet& j, const WeightSet& w) {
  Ecol ecol;
  record_error(pq, s.yc, a, b, &ecol, &s.qsum);
  ecol.removed_faces = s.faces;
  const NewVertex c{glm::vec3(place.x), j, w, place.t_attr};
  replace_wedges(m, s, a, b, c);
  rewire_faces(m, s, a, b, &ecol.edits);
  find_parents(m, s, a, b, &ecol.parents);
  move_vertex(m, pq, s.yc, s.qsum, a, b, c);
  return ecol;
}

}  // namespace pm::detail
