// The streaming reader (stream_reader.h): GLB framing, the JSON located just enough to find the
// stream section (json_locate.h), then the stream's records (docs/format.md, "The stream"), each
// parsed and checked whole before it changes anything.
#include "pm/stream_reader.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include "json_locate.h"

namespace pm {
namespace {

constexpr char kMagic[8] = {'S', 'K', 'P', 'M', 'S', 'T', 'R', 'M'};        // the first part
constexpr char kSplitsMagic[8] = {'S', 'K', 'P', 'M', 'S', 'P', 'L', 'T'};  // the second
constexpr uint64_t kStreamFormat = 1;
constexpr uint64_t kMaxAttributes = 64;  // per domain (read_wedge's scratch holds 4 values each)
enum Flags : uint8_t { kNormals = 1, kUvs = 2, kCosts = 4, kJoints16 = 8 };
// Per wedge: which fields repeat the previous wedge's (a seam's wedges share a position).
enum Same : uint8_t { kSamePosition = 1, kSameNormal = 2, kSameUv = 4, kSameInfluences = 8, kSameAttributes = 16, kSameAll = 31 };

template <class... Args>
[[noreturn]] void fail(const Args&... parts) {
  std::ostringstream s;
  (s << ... << parts);
  throw Failure(s.str());
}

// One complete record, read front to back; running past its end is a malformed record.
class Cursor {
 public:
  Cursor(const uint8_t* p, std::size_t n, const char* what) : p_(p), n_(n), what_(what) {}
  uint64_t varint() {
    uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      need(1);
      const uint8_t b = p_[i_++];
      v |= uint64_t(b & 0x7f) << shift;
      if (!(b & 0x80)) {
        if (shift == 63 && b > 1) fail(what_, ": varint overflows 64 bits");
        return v;
      }
    }
    fail(what_, ": varint longer than 10 bytes");
  }
  // A varint that must be <= hi.
  uint64_t count(uint64_t hi, const char* name) {
    const uint64_t v = varint();
    if (v > hi) fail(what_, ": ", name, " ", v, " out of range (at most ", hi, ")");
    return v;
  }
  uint8_t byte() {
    need(1);
    return p_[i_++];
  }
  float f32() {
    need(4);
    float f;
    std::memcpy(&f, p_ + i_, 4);
    i_ += 4;
    return f;
  }
  uint16_t u16() {
    need(2);
    uint16_t v = uint16_t(p_[i_] | (p_[i_ + 1] << 8));
    i_ += 2;
    return v;
  }
  std::string text(std::size_t n) {
    need(n);
    std::string s(reinterpret_cast<const char*>(p_ + i_), n);
    i_ += n;
    return s;
  }
  std::size_t left() const { return n_ - i_; }
  void end() {
    if (i_ != n_) fail(what_, ": ", n_ - i_, " bytes left over after its fields");
  }

 private:
  void need(std::size_t k) {
    if (n_ - i_ < k) fail(what_, ": ends inside a field (", n_, " bytes)");
  }
  const uint8_t* p_;
  std::size_t n_, i_ = 0;
  const char* what_;
};

float finite(float x, const char* what) {
  if (!std::isfinite(x)) fail(what, ": not finite");
  return x;
}

uint32_t bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

// A float stored as the varint of its bits XOR a reference's (close values share their high bits).
float xor_float(Cursor& c, float ref, const char* what) {
  const uint64_t x = c.varint();
  if (x > 0xffffffffu) fail(what, ": ", x, " does not fit 32 bits");
  const uint32_t u = uint32_t(x) ^ bits(ref);
  float f;
  std::memcpy(&f, &u, 4);
  return finite(f, what);
}

// One wedge's fields into d (primitive p), checked as validate() checks a loaded one; read whole
// before anything is appended, so every per-wedge array keeps one length. `ref` (the parent, else
// the previous wedge) is what floats are stored against, `prev` what a "same" flag repeats
// (kNoParent: none; arrival ids).
void read_wedge(Cursor& c, StreamDomain& d, uint32_t p, uint8_t flags, uint32_t ref, uint32_t prev) {
  const uint8_t same = c.byte();
  if (same & ~uint8_t(kSameAll)) fail("wedge flags ", int(same));
  if (same && prev == kNoParent) fail("the first wedge repeats a previous one");
  const bool normals = flags & kNormals, uvs = flags & kUvs;
  const int n = 4 * d.influence_sets;
  glm::vec3 x(0.0f), nrm(0.0f);
  glm::vec2 uv(0.0f);
  JointSet j{};
  WeightSet w{};
  const glm::vec3 rx = ref == kNoParent ? glm::vec3(0.0f) : d.positions[ref];
  if (same & kSamePosition) x = d.positions[prev];
  else
    for (int k = 0; k < 3; ++k) x[k] = xor_float(c, rx[k], "position");
  if (normals) {
    const glm::vec3 rn = ref == kNoParent ? glm::vec3(0.0f) : d.normals[ref];
    if (same & kSameNormal) nrm = d.normals[prev];
    else
      for (int k = 0; k < 3; ++k) nrm[k] = xor_float(c, rn[k], "normal");
  }
  if (uvs) {
    const glm::vec2 ru = ref == kNoParent ? glm::vec2(0.0f) : d.uvs[ref];
    if (same & kSameUv) uv = d.uvs[prev];
    else
      for (int k = 0; k < 2; ++k) uv[k] = xor_float(c, ru[k], "uv");
  }
  if (n > 0) {
    if (same & kSameInfluences) {
      j = d.joints[prev];
      w = d.weights[prev];
    } else {
      // The slots that hold a joint or a weight, then each one's joint and weight.
      const uint64_t mask = c.varint();
      if (mask >> n) fail("influence mask ", mask, " names slots past the ", n, " of the domain");
      double sum = 0;
      for (int k = 0; k < n; ++k) {
        if (!(mask >> k & 1)) continue;
        j[k] = (flags & kJoints16) ? c.u16() : c.byte();
        w[k] = xor_float(c, ref == kNoParent ? 0.0f : d.weights[ref][k], "weight");
        if (w[k] < 0.0f) fail("weight ", k, ": ", w[k], " (must be finite and >= 0)");
        sum += w[k];
      }
      if (std::abs(sum - 1.0) > 1e-3) fail("weights sum to ", sum, " (expected 1 within 1e-3)");
    }
  }
  float values[4 * kMaxAttributes];
  std::size_t nv = 0;
  for (const VertexAttribute& a : d.attributes)
    for (int k = 0; k < a.components; ++k, ++nv) {
      const std::size_t at = std::size_t(k);
      if (same & kSameAttributes) values[nv] = a.values[std::size_t(prev) * std::size_t(a.components) + at];
      else values[nv] = xor_float(c, ref == kNoParent ? 0.0f : a.values[std::size_t(ref) * std::size_t(a.components) + at], "attribute value");
    }
  d.positions.push_back(x);
  if (normals) d.normals.push_back(nrm);
  if (uvs) d.uvs.push_back(uv);
  if (n > 0) {
    d.joints.push_back(j);
    d.weights.push_back(w);
  }
  nv = 0;
  for (VertexAttribute& a : d.attributes)
    for (int k = 0; k < a.components; ++k) a.values.push_back(values[nv++]);
  d.primitive.push_back(p);
  d.local.push_back(uint32_t(d.wedges_of[p].size()));
  d.wedges_of[p].push_back(uint32_t(d.positions.size() - 1));
}

// A wedge reference: the distance back from the newest wedge of the domain (0: the newest).
uint32_t wedge_ref(Cursor& c, const StreamDomain& d, const char* what) {
  const uint64_t n = d.positions.size();
  const uint64_t back = c.varint();
  if (back >= n) fail(what, ": wedge reference ", back, " back, but only ", n, " wedges arrived");
  return uint32_t(n - 1 - back);
}

}  // namespace

StreamReader::StreamReader(Input input, StreamLimits limits) : input_(input), limits_(limits) {
  if (input_ == Input::kSection) in_stream_ = true;
}

bool StreamReader::fail(const std::string& message) {
  // Where the reader stood: the levels only once the stream's header told how many there are.
  std::ostringstream s;
  s << "stream: " << message << " (at byte " << consumed_;
  if (header_done_) s << "; level " << level_ << " of " << max_level_ << " reached";
  s << ")";
  return stop(s.str());
}

bool StreamReader::stop(const std::string& error) {
  if (error_.empty()) error_ = error;
  pending_.clear();
  pending_pos_ = 0;
  return false;
}

bool StreamReader::complete() const {
  return header_done_ && drawable() && splits_magic_ && level_ == max_level_ && error_.empty();
}

bool StreamReader::feed(const void* data, std::size_t size) {
  if (failed()) return false;
  received_ += size;
  const auto* p = static_cast<const uint8_t*>(data);
  pending_.insert(pending_.end(), p, p + size);
  try {
    consume();
  } catch (const Failure& f) {
    return fail(f.what());
  } catch (const std::bad_alloc&) {
    return fail("out of memory");
  }
  if (pending_pos_ > 0 && pending_pos_ * 2 >= pending_.size()) {
    pending_.erase(pending_.begin(), pending_.begin() + std::ptrdiff_t(pending_pos_));
    pending_pos_ = 0;
  }
  return !failed();
}

bool StreamReader::finish() {
  if (failed()) return false;
  if (!complete()) {
    // What was cut off, and how much of it had arrived (the reader has consumed only whole parts).
    std::ostringstream s;
    if (input_ == Input::kGlb && glb_stage_ == 0)
      s << "truncated inside the GLB header (" << received_ << " of its 20 bytes arrived)";
    else if (!json_done_ && input_ == Input::kGlb)
      s << "truncated inside the JSON chunk (" << received_ - consumed_ << " of its " << json_length_ << " bytes arrived)";
    else if (!header_done_)
      s << "truncated before the stream header (" << received_ << " bytes arrived)";
    else
      s << "truncated after " << received_ << " bytes";
    if (declared_size_ > 0) s << "; the file is " << declared_size_ << " bytes";
    if (header_done_) s << "; level " << level_ << " of " << max_level_ << " reached";
    return stop("stream: " + s.str());
  }
  return true;
}

// Whole records out of pending_, in the order the layout gives them.
void StreamReader::consume() {
  const bool glb = input_ == Input::kGlb;
  while (!failed()) {
    const std::size_t avail = pending_.size() - pending_pos_;
    if (glb && glb_stage_ < 3) {
      if (!take_glb_frame()) return;
      continue;
    }
    if (glb && !in_stream_) {  // the head, the animations and what follows the stream: skipped
      std::size_t skip = avail;
      if (part_ < 2) skip = std::size_t(std::min<uint64_t>(avail, range_[part_][0] - consumed_));
      pending_pos_ += skip;
      consumed_ += skip;
      if (part_ == 2 || consumed_ < range_[part_][0]) return;
      in_stream_ = true;
      continue;
    }
    if (glb && consumed_ == range_[part_][1]) {
      if (part_ == 0 && !drawable()) ::pm::fail("the stream's first part ends before the last base mesh");
      if (part_ == 1 && !complete()) ::pm::fail("the stream ends before its last split");
      in_stream_ = false;
      ++part_;
      continue;
    }
    if (glb && part_ == 0 && drawable()) ::pm::fail("bytes after the base meshes, inside the stream's first part");
    if (!magic_done_) {
      if (avail < sizeof kMagic) return;
      if (std::memcmp(pending_.data() + pending_pos_, kMagic, sizeof kMagic) != 0)
        ::pm::fail("the stream section does not start with 'SKPMSTRM'");
      pending_pos_ += sizeof kMagic;
      consumed_ += sizeof kMagic;
      magic_done_ = true;
      continue;
    }
    if (drawable() && !splits_magic_) {
      if (avail < sizeof kSplitsMagic) return;
      if (std::memcmp(pending_.data() + pending_pos_, kSplitsMagic, sizeof kSplitsMagic) != 0)
        ::pm::fail("the stream's second part does not start with 'SKPMSPLT'");
      pending_pos_ += sizeof kSplitsMagic;
      consumed_ += sizeof kSplitsMagic;
      splits_magic_ = true;
      continue;
    }
    if (complete()) {
      if (avail > 0) ::pm::fail("bytes after the last split, inside the stream section");
      return;
    }
    std::size_t length;
    if (!take_record(&length)) return;
    const uint8_t* rec = pending_.data() + pending_pos_;
    if (!header_done_) read_header(rec, length);
    else if (bases_done_ < domains_.size()) read_base(rec, length);
    else read_split(rec, length);
    pending_pos_ += length;
    consumed_ += length;
  }
}

// GLB header, JSON chunk, BIN chunk header; true when a stage was taken.
bool StreamReader::take_glb_frame() {
  const std::size_t have = pending_.size() - pending_pos_;
  const uint8_t* p = pending_.data() + pending_pos_;
  auto u32 = [&](std::size_t at) {
    uint32_t v;
    std::memcpy(&v, p + at, 4);
    return v;
  };
  auto take = [&](std::size_t n) {
    pending_pos_ += n;
    consumed_ += n;
  };
  if (glb_stage_ == 0) {
    if (have < 20) return false;
    if (std::memcmp(p, "glTF", 4) != 0) ::pm::fail("not a GLB file (no 'glTF' magic)");
    if (u32(4) != 2) ::pm::fail("GLB version ", u32(4), " (only 2 is read)");
    declared_size_ = u32(8);
    json_length_ = u32(12);
    if (u32(16) != 0x4E4F534Au) ::pm::fail("GLB chunk 0 is not a JSON chunk");
    if (json_length_ > limits_.max_json_bytes) ::pm::fail("JSON chunk of ", json_length_, " bytes (the limit is ", limits_.max_json_bytes, ")");
    if (20 + json_length_ + 8 > declared_size_) ::pm::fail("the GLB's length ", declared_size_, " leaves no BIN chunk after the JSON");
    take(20);
    glb_stage_ = 1;
    return true;
  }
  if (glb_stage_ == 1) {
    const uint64_t padded = (json_length_ + 3) & ~uint64_t(3);
    if (have < padded) return false;
    json_.assign(reinterpret_cast<const char*>(p), std::size_t(json_length_));
    take(std::size_t(padded));
    json_done_ = true;
    glb_stage_ = 2;
    return true;
  }
  if (have < 8) return false;
  const uint64_t bin_length = u32(0);
  if (u32(4) != 0x004E4942u) ::pm::fail("GLB chunk 1 is not a BIN chunk");
  take(8);
  bin_begin_ = consumed_;
  if (bin_begin_ + bin_length > declared_size_) ::pm::fail("the BIN chunk runs past the GLB's length ", declared_size_);
  locate_stream();
  if (stream_end() > bin_begin_ + bin_length) ::pm::fail("the stream runs past the BIN chunk");
  glb_stage_ = 3;
  return true;
}

void StreamReader::locate_stream() {
  const detail::StreamLocation at = detail::locate_stream(json_);
  for (int k = 0; k < 2; ++k) {
    range_[k][0] = bin_begin_ + at.offset[k];
    range_[k][1] = range_[k][0] + at.length[k];
  }
}

// A varint length and that many bytes, whole in pending_; the length's bytes are taken.
bool StreamReader::take_record(std::size_t* length) {
  const std::size_t have = pending_.size() - pending_pos_;
  const uint8_t* p = pending_.data() + pending_pos_;
  uint64_t v = 0;
  std::size_t i = 0;
  for (;; ++i) {
    if (i == have) return false;
    if (i == 10) ::pm::fail("record length longer than 10 bytes");
    v |= uint64_t(p[i] & 0x7f) << (7 * i);
    if (!(p[i] & 0x80)) break;
  }
  if (v > limits_.max_record_bytes) ::pm::fail("record of ", v, " bytes (the limit is ", limits_.max_record_bytes, ")");
  if (input_ == Input::kGlb && consumed_ + i + 1 + v > range_[part_][1])
    ::pm::fail("a record of ", v, " bytes runs past the end of the stream's ", part_ == 0 ? "first" : "second", " part");
  if (have - i - 1 < v) return false;
  pending_pos_ += i + 1;
  consumed_ += i + 1;
  *length = std::size_t(v);
  return true;
}

void StreamReader::read_header(const uint8_t* rec, std::size_t n) {
  Cursor c(rec, n, "stream header");
  const uint64_t format = c.varint();
  if (format != kStreamFormat) ::pm::fail("stream format ", format, " (this reader reads ", kStreamFormat, ")");
  const std::size_t domains = c.count(limits_.max_domains, "domain count");
  uint64_t total_prims = 0;
  for (std::size_t di = 0; di < domains; ++di) {
    StreamDomain d;
    d.skin = int(c.count(0x7fffffff, "skin")) - 1;
    d.influence_sets = int(c.count(kMaxInfluenceSets, "influence sets"));
    const uint8_t flags = c.byte();
    if (flags & ~uint8_t(kNormals | kUvs | kCosts | kJoints16)) ::pm::fail("domain ", di, ": unknown flags ", int(flags));
    d.has_costs = flags & kCosts;
    const std::size_t attrs = c.count(kMaxAttributes, "attribute count");
    for (std::size_t a = 0; a < attrs; ++a) {
      VertexAttribute va;
      va.name = c.text(c.count(256, "attribute name length"));
      va.target = int(c.count(0x7fffffff, "attribute target")) - 1;
      const uint8_t kind = c.byte();
      if (kind > uint8_t(AttributeKind::kMorph)) ::pm::fail("domain ", di, ": attribute kind ", int(kind));
      va.kind = AttributeKind(kind);
      va.components = c.byte();
      if (va.components < 1 || va.components > 4) ::pm::fail("domain ", di, ": attribute with ", va.components, " components");
      va.component_type = int(c.count(0xffff, "component type"));
      va.normalized = c.byte() != 0;
      d.attributes.push_back(std::move(va));
    }
    const std::size_t prims = c.count(0xffff, "primitive count");
    if (prims == 0) ::pm::fail("domain ", di, ": no primitives");
    total_prims += prims;
    if (total_prims > limits_.max_primitives) ::pm::fail("more than ", limits_.max_primitives, " primitives");
    uint64_t wedges = 0, faces = 0;
    for (std::size_t pi = 0; pi < prims; ++pi) {
      PmPrimitive p;
      p.mesh = int(c.count(0x7fffffff, "mesh"));
      p.primitive = int(c.count(0x7fffffff, "primitive"));
      p.material = int(c.count(0x7fffffff, "material")) - 1;
      p.wedge_count = uint32_t(c.count(0xffffffffu, "wedge count"));
      p.face_count = uint32_t(c.count(0xffffffffu, "face count"));
      p.base_wedges = uint32_t(c.count(p.wedge_count, "base wedges"));
      p.base_faces = uint32_t(c.count(p.face_count, "base faces"));
      p.wedge_begin = uint32_t(wedges);
      p.face_begin = uint32_t(faces);
      wedges += p.wedge_count;
      faces += p.face_count;
      if (wedges > 0xffffffffull || 3 * faces > 0xffffffffull) ::pm::fail("domain ", di, ": more than 2^32 wedges or corners");
      for (std::size_t a = 0; a < attrs; ++a) p.has_attribute.push_back(c.byte() != 0);
      d.primitives.push_back(std::move(p));
    }
    d.vsplit_count = c.count(0xffffffffu, "split count");
    max_level_ += d.vsplit_count;
    d.faces.resize(prims);
    d.wedges_of.resize(prims);
    d.base_faces.assign(prims, 0);
    d.base_indices.resize(prims);
    domains_.push_back(std::move(d));
    flags_.push_back(flags);
  }
  c.end();
  header_done_ = true;
}

void StreamReader::read_base(const uint8_t* rec, std::size_t n) {
  const std::size_t di = bases_done_;
  StreamDomain& d = domains_[di];
  const uint8_t flags = flags_[di];
  Cursor c(rec, n, "base mesh");
  try {
    for (uint32_t p = 0; p < d.primitives.size(); ++p) {
      const PmPrimitive& prim = d.primitives[p];
      const std::size_t first = d.positions.size();
      // Each wedge takes at least a byte: a count the record cannot hold is refused before any
      // memory is taken for it.
      if (uint64_t(prim.base_wedges) > c.left()) ::pm::fail("primitive ", p, ": ", prim.base_wedges, " base wedges do not fit the record");
      for (uint32_t w = 0; w < prim.base_wedges; ++w) {
        const uint32_t prev = d.positions.empty() ? kNoParent : uint32_t(d.positions.size() - 1);
        read_wedge(c, d, p, flags, prev, prev);
        d.parent.push_back(kNoParent);
      }
      if (uint64_t(prim.base_faces) * 3 > c.left()) ::pm::fail("primitive ", p, ": ", prim.base_faces, " base faces do not fit the record");
      std::vector<uint32_t>& faces = d.faces[p];
      for (uint64_t k = 0; k < 3ull * prim.base_faces; ++k) {
        const uint64_t local = c.varint();
        if (local >= prim.base_wedges) ::pm::fail("primitive ", p, ": base face wedge ", local, " of ", prim.base_wedges);
        faces.push_back(uint32_t(first + local));
      }
      d.base_faces[p] = prim.base_faces;
      d.base_indices[p] = faces;
    }
    c.end();
  } catch (const Failure& f) {
    ::pm::fail("domain ", di, ": ", f.what());
  }
  d.base_arrived = true;
  ++bases_done_;
  ++version_;
}

void StreamReader::read_split(const uint8_t* rec, std::size_t n) {
  Cursor c(rec, n, "split");
  const std::size_t di = c.count(domains_.size() - 1, "domain");
  StreamDomain& d = domains_[di];
  const uint8_t flags = flags_[di];
  if (d.splits.size() == d.vsplit_count) ::pm::fail("domain ", di, ": a split past its ", d.vsplit_count, " declared");
  // Parsed into locals first: nothing changes unless the whole record is sound. New wedges are
  // appended (and removed again on failure).
  const std::size_t wedges_before = d.positions.size();
  const std::size_t prims = d.primitives.size();
  auto roll_back = [&]() {
    for (std::size_t w = d.positions.size(); w-- > wedges_before;) d.wedges_of[d.primitive[w]].pop_back();
    d.positions.resize(wedges_before);
    if (flags & kNormals) d.normals.resize(wedges_before);
    if (flags & kUvs) d.uvs.resize(wedges_before);
    if (d.influence_sets > 0) {
      d.joints.resize(wedges_before);
      d.weights.resize(wedges_before);
    }
    for (VertexAttribute& a : d.attributes) a.values.resize(wedges_before * std::size_t(a.components));
    d.parent.resize(wedges_before);
    d.primitive.resize(wedges_before);
    d.local.resize(wedges_before);
  };
  std::vector<StreamDomain::Corner> corners;
  std::vector<uint32_t> faces;
  try {
    const uint64_t new_wedges = c.count(c.left() / 3, "new wedge count");  // primitive, parent, flags
    for (uint64_t k = 0; k < new_wedges; ++k) {
      const uint32_t p = uint32_t(c.count(prims - 1, "primitive"));
      if (d.wedges_of[p].size() >= d.primitives[p].wedge_count)
        ::pm::fail("primitive ", p, ": more wedges than the ", d.primitives[p].wedge_count, " declared");
      // The parent first: 0 none, 1 itself, else 2 + the distance back from the newest wedge.
      const uint64_t back = c.varint();
      const uint64_t have = d.positions.size();
      if (back >= 2 && back - 2 >= have) ::pm::fail("parent reference ", back - 2, " back, but only ", have, " wedges arrived");
      const uint32_t parent = back == 0 ? kNoParent : back == 1 ? uint32_t(have) : uint32_t(have - 1 - (back - 2));
      const uint32_t prev = have == 0 ? kNoParent : uint32_t(have - 1);
      read_wedge(c, d, p, flags, back >= 2 ? parent : prev, prev);
      d.parent.push_back(parent);
    }
    const uint64_t ncorners = c.count(c.left(), "corner count");
    for (uint64_t k = 0; k < ncorners; ++k) {
      // 2 x corner + 1 when primitive, coarse and fine repeat the previous corner's.
      const uint64_t h = c.varint();
      StreamDomain::Corner ch;
      if (h & 1) {
        if (corners.empty()) ::pm::fail("the first corner repeats a previous one");
        ch = corners.back();
      } else {
        ch.primitive = uint32_t(c.count(prims - 1, "corner primitive"));
        ch.coarse = wedge_ref(c, d, "corner coarse");
        ch.fine = wedge_ref(c, d, "corner fine");
        if (d.primitive[ch.coarse] != ch.primitive || d.primitive[ch.fine] != ch.primitive)
          ::pm::fail("corner ", h >> 1, ": a wedge outside primitive ", ch.primitive);
      }
      const uint64_t live_corners = d.faces[ch.primitive].size();
      if ((h >> 1) >= live_corners)
        ::pm::fail("corner ", h >> 1, " of primitive ", ch.primitive, " is not in one of its ", live_corners / 3, " live faces");
      ch.corner = uint32_t(h >> 1);
      corners.push_back(ch);
    }
    const uint64_t nfaces = c.count(c.left() / 3, "face count");
    std::vector<uint32_t> added(prims, 0);
    for (uint64_t k = 0; k < nfaces; ++k) {
      uint32_t w[3];
      for (uint32_t& x : w) x = wedge_ref(c, d, "face");
      const uint32_t p = d.primitive[w[0]];
      if (d.primitive[w[1]] != p || d.primitive[w[2]] != p) ::pm::fail("face ", k, ": wedges in different primitives");
      if (d.faces[p].size() / 3 + ++added[p] > d.primitives[p].face_count)
        ::pm::fail("primitive ", p, ": more faces than the ", d.primitives[p].face_count, " declared");
      faces.insert(faces.end(), w, w + 3);
    }
    const float error = xor_float(c, d.errors.empty() ? 0.0f : d.errors.back(), "error");
    if (!std::isfinite(error) || error < 0.0f) ::pm::fail("error ", error, " (must be finite and >= 0)");
    if (!d.errors.empty() && error > d.errors.back()) ::pm::fail("error ", error, " > the previous split's ", d.errors.back());
    float cost = 0;
    if (d.has_costs) {
      cost = xor_float(c, d.costs.empty() ? 0.0f : d.costs.back(), "cost");
      if (!std::isfinite(cost) || cost < 0.0f) ::pm::fail("cost ", cost, " (must be finite and >= 0)");
      if (!d.costs.empty() && cost > d.costs.back()) ::pm::fail("cost ", cost, " > the previous split's ", d.costs.back());
    }
    c.end();
    // Corners change in order: each must find its coarse wedge (a corner may change twice).
    std::vector<std::pair<uint32_t*, uint32_t>> undo;
    for (const StreamDomain::Corner& ch : corners) {
      uint32_t& slot = d.faces[ch.primitive][ch.corner];
      if (slot != ch.coarse) {
        for (auto it = undo.rbegin(); it != undo.rend(); ++it) *it->first = it->second;
        ::pm::fail("corner ", ch.corner, " of primitive ", ch.primitive, " holds wedge ", slot, ", the split says ", ch.coarse);
      }
      undo.emplace_back(&slot, slot);
      slot = ch.fine;
    }
    d.errors.push_back(error);
    if (d.has_costs) d.costs.push_back(cost);
  } catch (const Failure& f) {
    roll_back();
    ::pm::fail("domain ", di, " split ", d.splits.size(), ": ", f.what());
  }
  d.splits.push_back({uint32_t(d.corners.size()), uint32_t(d.split_faces.size() / 3)});
  d.corners.insert(d.corners.end(), corners.begin(), corners.end());
  d.split_faces.insert(d.split_faces.end(), faces.begin(), faces.end());
  for (std::size_t f = 0; f < faces.size(); f += 3) {
    std::vector<uint32_t>& live = d.faces[d.primitive[faces[f]]];
    live.insert(live.end(), faces.begin() + std::ptrdiff_t(f), faces.begin() + std::ptrdiff_t(f) + 3);
  }
  ++level_;
  ++version_;
}

uint32_t StreamReader::container_wedge(std::size_t d, uint32_t arrival) const {
  const StreamDomain& s = domains_[d];
  return s.primitives[s.primitive[arrival]].wedge_begin + s.local[arrival];
}

ProgressiveMesh StreamReader::snapshot(std::size_t di) const {
  const StreamDomain& s = domains_[di];
  ProgressiveMesh pm;
  pm.skin = s.skin;
  pm.influence_sets = s.influence_sets;
  // Each primitive sized to what arrived.
  uint32_t wedges = 0, faces = 0;
  std::vector<uint32_t> id(s.positions.size());  // arrival -> snapshot id
  for (std::size_t p = 0; p < s.primitives.size(); ++p) {
    PmPrimitive prim = s.primitives[p];
    prim.wedge_begin = wedges;
    prim.wedge_count = uint32_t(s.wedges_of[p].size());
    prim.face_begin = faces;
    prim.face_count = uint32_t(s.faces[p].size() / 3);
    prim.base_wedges = std::min(prim.base_wedges, prim.wedge_count);
    prim.base_faces = s.base_faces[p];
    for (uint32_t a : s.wedges_of[p]) id[a] = wedges++;
    faces += prim.face_count;
    pm.primitives.push_back(std::move(prim));
  }
  const std::size_t n = s.positions.size();
  auto gather = [&](const auto& from, auto& to) {
    if (from.empty()) return;
    to.resize(n);
    for (std::size_t a = 0; a < n; ++a) to[id[a]] = from[a];
  };
  gather(s.positions, pm.positions);
  gather(s.normals, pm.normals);
  gather(s.uvs, pm.uvs);
  gather(s.joints, pm.joints);
  gather(s.weights, pm.weights);
  pm.parent.resize(n);
  for (std::size_t a = 0; a < n; ++a) pm.parent[id[a]] = s.parent[a] == kNoParent ? kNoParent : id[s.parent[a]];
  for (const VertexAttribute& from : s.attributes) {
    VertexAttribute to = from;
    const std::size_t k = std::size_t(from.components);
    for (std::size_t a = 0; a < n; ++a) std::copy_n(from.values.begin() + a * k, k, to.values.begin() + id[a] * k);
    pm.attributes.push_back(std::move(to));
  }
  for (std::size_t p = 0; p < s.primitives.size(); ++p)
    for (uint32_t a : s.base_indices[p]) pm.base_indices.push_back(id[a]);
  pm.corner_offsets.push_back(0);
  pm.face_offsets.push_back(0);
  for (std::size_t i = 0; i < s.splits.size(); ++i) {
    const std::size_t c_end = i + 1 < s.splits.size() ? s.splits[i + 1].corner_begin : s.corners.size();
    const std::size_t f_end = i + 1 < s.splits.size() ? s.splits[i + 1].face_begin : s.split_faces.size() / 3;
    for (std::size_t c = s.splits[i].corner_begin; c < c_end; ++c) {
      const StreamDomain::Corner& ch = s.corners[c];
      pm.corners.push_back({3 * pm.primitives[ch.primitive].face_begin + ch.corner, id[ch.coarse], id[ch.fine]});
    }
    for (std::size_t f = 3 * std::size_t(s.splits[i].face_begin); f < 3 * f_end; ++f) pm.face_wedges.push_back(id[s.split_faces[f]]);
    pm.corner_offsets.push_back(uint32_t(pm.corners.size()));
    pm.face_offsets.push_back(uint32_t(pm.face_wedges.size() / 3));
  }
  pm.errors = s.errors;
  pm.costs = s.costs;
  return pm;
}

Expected<std::vector<ProgressiveMesh>> StreamReader::domains_complete() const {
  if (failed()) return Error{error_};
  if (!complete()) return Error{"stream: incomplete (level " + std::to_string(level_) + " of " + std::to_string(max_level_) + ")"};
  std::vector<ProgressiveMesh> out;
  for (std::size_t d = 0; d < domains_.size(); ++d) {
    const StreamDomain& s = domains_[d];
    for (std::size_t p = 0; p < s.primitives.size(); ++p)
      if (s.wedges_of[p].size() != s.primitives[p].wedge_count || s.faces[p].size() / 3 != s.primitives[p].face_count)
        return Error{"stream: domain " + std::to_string(d) + " primitive " + std::to_string(p) + ": " +
                     std::to_string(s.wedges_of[p].size()) + " wedges and " + std::to_string(s.faces[p].size() / 3) +
                     " faces arrived, the header declares " + std::to_string(s.primitives[p].wedge_count) + " and " +
                     std::to_string(s.primitives[p].face_count)};
    ProgressiveMesh pm = snapshot(d);
    auto valid = validate(pm);
    if (!valid) return Error{"stream: domain " + std::to_string(d) + ": " + valid.error().message};
    out.push_back(std::move(pm));
  }
  return out;
}

}  // namespace pm
