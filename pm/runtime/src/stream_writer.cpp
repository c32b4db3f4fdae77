// The stream section's encoder (encode_stream in stream_reader.h; the layout in docs/format.md,
// "The stream"): wedge ids become arrival ids, referenced as a distance back from the newest
// wedge, so the records of recent splits take one or two bytes per index.
#include <cstring>
#include <sstream>

#include "pm/split_order.h"
#include "pm/stream_reader.h"

namespace pm {
namespace {

constexpr char kMagic[8] = {'S', 'K', 'P', 'M', 'S', 'T', 'R', 'M'};
constexpr char kSplitsMagic[8] = {'S', 'K', 'P', 'M', 'S', 'P', 'L', 'T'};
enum Flags : uint8_t { kNormals = 1, kUvs = 2, kCosts = 4, kJoints16 = 8 };
enum Same : uint8_t { kSamePosition = 1, kSameNormal = 2, kSameUv = 4, kSameInfluences = 8, kSameAttributes = 16 };

template <class... Args>
[[noreturn]] void fail(const Args&... parts) {
  std::ostringstream s;
  s << "stream encoder: ";
  (s << ... << parts);
  throw Failure(s.str());
}

struct Bytes {
  std::vector<uint8_t> b;
  void varint(uint64_t v) {
    while (v >= 0x80) {
      b.push_back(uint8_t(v | 0x80));
      v >>= 7;
    }
    b.push_back(uint8_t(v));
  }
  void byte(uint8_t x) { b.push_back(x); }
  void f32(float f) {
    uint8_t x[4];
    std::memcpy(x, &f, 4);
    b.insert(b.end(), x, x + 4);
  }
  void u16(uint16_t v) {
    b.push_back(uint8_t(v));
    b.push_back(uint8_t(v >> 8));
  }
  // Appends `rec` framed by its length.
  void record(const Bytes& rec) {
    varint(rec.b.size());
    b.insert(b.end(), rec.b.begin(), rec.b.end());
  }
};

uint8_t flags_of(const ProgressiveMesh& pm) {
  uint8_t f = 0;
  if (!pm.normals.empty()) f |= kNormals;
  if (!pm.uvs.empty()) f |= kUvs;
  if (!pm.costs.empty()) f |= kCosts;
  for (const JointSet& j : pm.joints)
    for (int k = 0; k < 4 * pm.influence_sets; ++k)
      if (j[k] > 255) f |= kJoints16;
  return f;
}

// Per domain: container id -> arrival id, as the reader will number them.
struct Arrival {
  static constexpr uint32_t kNone = 0xffffffffu;
  std::vector<uint32_t> id;
  std::vector<uint32_t> active;  // per primitive: wedges arrived
  uint32_t count = 0;
  uint32_t last = kNone;         // the container id of the newest wedge
  uint32_t back(uint32_t w) const {
    if (id[w] == kNone) fail("wedge ", w, " is used before it arrives");
    return count - 1 - id[w];
  }
};

uint32_t bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

// Wedge w's record: a byte of fields that repeat `prev`'s, then the others, floats stored against
// `ref`'s (kNone: zeros), influences as a slot mask and each slot's joint and weight.
void wedge(Bytes& out, const ProgressiveMesh& pm, uint8_t flags, uint32_t w, uint32_t ref, uint32_t prev) {
  const int n = 4 * pm.influence_sets;
  auto same_attributes = [&] {
    for (const VertexAttribute& a : pm.attributes)
      for (int k = 0; k < a.components; ++k)
        if (bits(a.values[std::size_t(w) * std::size_t(a.components) + std::size_t(k)]) !=
            bits(a.values[std::size_t(prev) * std::size_t(a.components) + std::size_t(k)]))
          return false;
    return true;
  };
  auto same3 = [](const glm::vec3& a, const glm::vec3& b) { return bits(a.x) == bits(b.x) && bits(a.y) == bits(b.y) && bits(a.z) == bits(b.z); };
  uint8_t same = 0;
  if (prev != Arrival::kNone) {
    if (same3(pm.positions[w], pm.positions[prev])) same |= kSamePosition;
    if ((flags & kNormals) && same3(pm.normals[w], pm.normals[prev])) same |= kSameNormal;
    if ((flags & kUvs) && bits(pm.uvs[w].x) == bits(pm.uvs[prev].x) && bits(pm.uvs[w].y) == bits(pm.uvs[prev].y)) same |= kSameUv;
    if (n > 0 && pm.joints[w] == pm.joints[prev] && std::equal(pm.weights[w].begin(), pm.weights[w].end(), pm.weights[prev].begin(),
                                                               [](float a, float b) { return bits(a) == bits(b); }))
      same |= kSameInfluences;
    if (!pm.attributes.empty() && same_attributes()) same |= kSameAttributes;
  }
  out.byte(same);
  auto xf = [&](float v, float r) { out.varint(bits(v) ^ bits(r)); };
  const bool has_ref = ref != Arrival::kNone;
  if (!(same & kSamePosition))
    for (int k = 0; k < 3; ++k) xf(pm.positions[w][k], has_ref ? pm.positions[ref][k] : 0.0f);
  if ((flags & kNormals) && !(same & kSameNormal))
    for (int k = 0; k < 3; ++k) xf(pm.normals[w][k], has_ref ? pm.normals[ref][k] : 0.0f);
  if ((flags & kUvs) && !(same & kSameUv))
    for (int k = 0; k < 2; ++k) xf(pm.uvs[w][k], has_ref ? pm.uvs[ref][k] : 0.0f);
  if (n > 0 && !(same & kSameInfluences)) {
    uint64_t mask = 0;
    for (int k = 0; k < n; ++k)
      if (pm.weights[w][k] != 0.0f || bits(pm.weights[w][k]) != 0 || pm.joints[w][k] != 0) mask |= uint64_t(1) << k;
    out.varint(mask);
    for (int k = 0; k < n; ++k) {
      if (!(mask >> k & 1)) continue;
      if (flags & kJoints16) out.u16(pm.joints[w][k]);
      else out.byte(uint8_t(pm.joints[w][k]));
      xf(pm.weights[w][k], has_ref ? pm.weights[ref][k] : 0.0f);
    }
  }
  if (!(same & kSameAttributes))
    for (const VertexAttribute& a : pm.attributes)
      for (int k = 0; k < a.components; ++k)
        xf(a.values[std::size_t(w) * std::size_t(a.components) + std::size_t(k)],
           has_ref ? a.values[std::size_t(ref) * std::size_t(a.components) + std::size_t(k)] : 0.0f);
}

void header(Bytes& out, const std::vector<ProgressiveMesh>& domains) {
  Bytes h;
  h.varint(1);  // stream format
  h.varint(domains.size());
  for (const ProgressiveMesh& pm : domains) {
    h.varint(uint64_t(pm.skin + 1));
    h.varint(uint64_t(pm.influence_sets));
    h.byte(flags_of(pm));
    h.varint(pm.attributes.size());
    for (const VertexAttribute& a : pm.attributes) {
      if (a.name.size() > 256) fail("attribute name of ", a.name.size(), " bytes");
      h.varint(a.name.size());
      h.b.insert(h.b.end(), a.name.begin(), a.name.end());
      h.varint(uint64_t(a.target + 1));
      h.byte(uint8_t(a.kind));
      h.byte(uint8_t(a.components));
      h.varint(uint64_t(a.component_type));
      h.byte(a.normalized ? 1 : 0);
    }
    h.varint(pm.primitives.size());
    for (const PmPrimitive& p : pm.primitives) {
      h.varint(uint64_t(p.mesh));
      h.varint(uint64_t(p.primitive));
      h.varint(uint64_t(p.material + 1));
      h.varint(p.wedge_count);
      h.varint(p.face_count);
      h.varint(p.base_wedges);
      h.varint(p.base_faces);
      for (std::size_t a = 0; a < pm.attributes.size(); ++a)
        h.byte(a >= p.has_attribute.size() || p.has_attribute[a] ? 1 : 0);
    }
    h.varint(pm.vsplit_count());
  }
  out.record(h);
}

void base(Bytes& out, const ProgressiveMesh& pm, Arrival& arr) {
  Bytes r;
  const uint8_t flags = flags_of(pm);
  std::size_t next_face = 0;
  for (std::size_t p = 0; p < pm.primitives.size(); ++p) {
    const PmPrimitive& prim = pm.primitives[p];
    for (uint32_t k = 0; k < prim.base_wedges; ++k) {
      const uint32_t w = prim.wedge_begin + k;
      wedge(r, pm, flags, w, arr.last, arr.last);
      arr.id[w] = arr.count++;
      arr.last = w;
    }
    arr.active[p] = prim.base_wedges;
    for (std::size_t c = 0; c < 3ull * prim.base_faces; ++c) {
      const uint32_t w = pm.base_indices[3 * next_face + c];
      if (w < prim.wedge_begin || w - prim.wedge_begin >= prim.base_wedges)
        fail("primitive ", p, ": base face wedge ", w, " is not a base wedge of it");
      r.varint(w - prim.wedge_begin);
    }
    next_face += prim.base_faces;
  }
  out.record(r);
}

void split(Bytes& out, const ProgressiveMesh& pm, uint32_t domain, std::size_t i, Arrival& arr) {
  Bytes r;
  const uint8_t flags = flags_of(pm);
  r.varint(domain);
  // The wedges this split activates: per primitive, up to the highest one it references.
  std::vector<uint32_t> upto(arr.active);
  auto see = [&](uint32_t w) {
    const int p = pm.primitive_of_wedge(w);
    if (p < 0) fail("wedge ", w, " out of range");
    upto[std::size_t(p)] = std::max(upto[std::size_t(p)], w - pm.primitives[std::size_t(p)].wedge_begin + 1);
  };
  for (uint32_t c = pm.corner_offsets[i]; c < pm.corner_offsets[i + 1]; ++c) {
    see(pm.corners[c].coarse);
    see(pm.corners[c].fine);
  }
  for (uint32_t f = 3 * pm.face_offsets[i]; f < 3 * pm.face_offsets[i + 1]; ++f) see(pm.face_wedges[f]);
  uint64_t fresh = 0;
  for (std::size_t p = 0; p < upto.size(); ++p) fresh += upto[p] - arr.active[p];
  r.varint(fresh);
  for (std::size_t p = 0; p < upto.size(); ++p)
    for (uint32_t k = arr.active[p]; k < upto[p]; ++k) {
      const uint32_t w = pm.primitives[p].wedge_begin + k;
      r.varint(p);
      // The parent: 0 none, 1 itself, else 2 + its distance back from the newest wedge.
      const uint32_t parent = pm.parent[w];
      const bool far = parent != kNoParent && parent != w;
      if (parent == kNoParent) r.varint(0);
      else if (parent == w) r.varint(1);
      else r.varint(uint64_t(arr.back(parent)) + 2);
      wedge(r, pm, flags, w, far ? parent : arr.last, arr.last);
      arr.id[w] = arr.count++;
      arr.last = w;
      arr.active[p] = k + 1;
    }
  // Corners: 2 x the corner within its primitive + 1 when it repeats the previous corner's
  // primitive, coarse and fine wedges (a split moves a fan of corners from one wedge to another);
  // else the primitive and both wedges follow.
  r.varint(pm.corner_offsets[i + 1] - pm.corner_offsets[i]);
  for (uint32_t c = pm.corner_offsets[i]; c < pm.corner_offsets[i + 1]; ++c) {
    const CornerChange& ch = pm.corners[c];
    const int p = pm.primitive_of_wedge(ch.coarse);
    const PmPrimitive& prim = pm.primitives[std::size_t(p)];
    const bool repeat = c > pm.corner_offsets[i] && pm.corners[c - 1].coarse == ch.coarse && pm.corners[c - 1].fine == ch.fine;
    r.varint(2 * uint64_t(ch.corner - 3 * prim.face_begin) + (repeat ? 1 : 0));
    if (repeat) continue;
    r.varint(uint64_t(p));
    r.varint(arr.back(ch.coarse));
    r.varint(arr.back(ch.fine));
  }
  r.varint(pm.face_offsets[i + 1] - pm.face_offsets[i]);
  for (uint32_t f = 3 * pm.face_offsets[i]; f < 3 * pm.face_offsets[i + 1]; ++f) r.varint(arr.back(pm.face_wedges[f]));
  // Against the domain's previous split: errors and costs fall slowly.
  r.varint(bits(pm.errors[i]) ^ (i > 0 ? bits(pm.errors[i - 1]) : 0u));
  if (flags & kCosts) r.varint(bits(pm.costs[i]) ^ (i > 0 ? bits(pm.costs[i - 1]) : 0u));
  out.record(r);
}

}  // namespace

EncodedStream encode_stream(const std::vector<ProgressiveMesh>& domains) {
  Bytes out, splits;
  splits.b.assign(kSplitsMagic, kSplitsMagic + sizeof kSplitsMagic);
  out.b.assign(kMagic, kMagic + sizeof kMagic);
  header(out, domains);
  std::vector<Arrival> arrival(domains.size());
  for (std::size_t d = 0; d < domains.size(); ++d) {
    arrival[d].id.assign(domains[d].wedge_count(), Arrival::kNone);
    arrival[d].active.assign(domains[d].primitives.size(), 0);
    base(out, domains[d], arrival[d]);
  }
  const SplitOrder order(domains);
  std::vector<std::size_t> next(domains.size(), 0);
  for (std::size_t s = 0; s < order.max_level(); ++s) {
    const uint32_t d = order.domain_of(s);
    split(splits, domains[d], d, next[d]++, arrival[d]);
  }
  return {std::move(out.b), std::move(splits.b)};
}

}  // namespace pm
