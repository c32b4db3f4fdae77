// Reading a streamable container (format 3.x, docs/format.md) as its bytes arrive: fed chunks of
// any size, it applies every vertex split whose record is complete, so at every moment it holds the
// finest complete level of the model (the base meshes, then a prefix of the model's split order).
// Everything is untrusted: a record is checked before it changes anything, memory grows with the
// bytes that arrived (never with a count the file declares), and a damaged or truncated stream
// stops at its last valid level with an error. Standard library + GLM only.
//
// Wedges are numbered in arrival order across the domain (base wedges primitive by primitive,
// then those each split activates), so vertex buffers only ever grow at the end; the faces of
// primitive p are its own list, in slot order. snapshot() gives the same data as ProgressiveMesh
// (container numbering), and once complete() the domains as load_container() gives them.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "pm/progressive_mesh.h"

namespace pm {

struct StreamLimits {
  uint64_t max_json_bytes = 64ull << 20;     // a larger JSON chunk is refused
  uint64_t max_record_bytes = 256ull << 20;  // one header, base or split record
  uint32_t max_domains = 4096, max_primitives = 65536;
};

// One domain as far as it arrived.
struct StreamDomain {
  int skin = -1;
  int influence_sets = 0;
  bool has_costs = false;
  // As declared by the stream header (wedge_begin/face_begin from the declared counts); only
  // checked against what arrives, never used to size anything.
  std::vector<PmPrimitive> primitives;
  std::vector<VertexAttribute> attributes;  // names and layout; values per arrived wedge
  std::size_t vsplit_count = 0;             // declared

  // Per arrived wedge (arrival order).
  std::vector<glm::vec3> positions, normals;
  std::vector<glm::vec2> uvs;
  std::vector<JointSet> joints;
  std::vector<WeightSet> weights;
  std::vector<uint32_t> parent;      // arrival id of the wedge it splits from, kNoParent for base wedges
  std::vector<uint32_t> primitive;   // the primitive it belongs to
  std::vector<uint32_t> local;       // its index within that primitive (container numbering)

  // Per primitive: the live faces, 3 arrival ids each, in slot order.
  std::vector<std::vector<uint32_t>> faces;
  // Per primitive: its arrived wedges in container order (arrival ids).
  std::vector<std::vector<uint32_t>> wedges_of;

  // The records applied so far (arrival numbering), to rebuild a ProgressiveMesh.
  struct Split {
    uint32_t corner_begin, face_begin;  // into corners / split_faces
  };
  struct Corner {
    uint32_t primitive, corner;  // corner = 3 * slot within the primitive + k
    uint32_t coarse, fine;       // arrival ids
  };
  std::vector<uint32_t> base_faces;                  // per primitive: its base face count
  std::vector<std::vector<uint32_t>> base_indices;   // per primitive: its base faces as they arrived
  std::vector<Split> splits;         // applied
  std::vector<Corner> corners;
  std::vector<uint32_t> split_faces;  // 3 arrival ids per face a split added
  std::vector<float> errors, costs;

  bool base_arrived = false;
  std::size_t level() const { return splits.size(); }
};

class StreamReader {
 public:
  enum class Input {
    kGlb,      // the bytes of a .glb from its first byte
    kSection,  // only the stream section (the bytes of the extension's stream bufferView)
  };
  explicit StreamReader(Input input = Input::kGlb, StreamLimits limits = {});

  // The next bytes. Returns false once the stream failed (error() says why and where); bytes
  // after the stream section (the full-detail data, images) are counted and ignored.
  bool feed(const void* data, std::size_t size);
  // No more bytes will come: an incomplete stream becomes an error naming where it stopped (the
  // level reached stays usable). Returns complete().
  bool finish();

  bool failed() const { return !error_.empty(); }
  const std::string& error() const { return error_; }
  bool complete() const;                      // every declared split applied
  uint64_t bytes() const { return received_; }
  uint64_t declared_size() const { return declared_size_; }  // the GLB header's length (0 before)

  // The GLB's JSON chunk once it arrived (empty before; kSection: always empty).
  std::string_view json() const { return json_done_ ? std::string_view(json_) : std::string_view(); }
  // File offsets (kGlb), 0 until the JSON arrived: where the BIN chunk's data starts, and the
  // stream's two parts: [stream_begin, bases_end) the header and the base meshes, [splits_begin,
  // stream_end) the splits. BIN before stream_begin() is the head (skins, the meshes that are not
  // simplified); [bases_end, splits_begin) holds the animations.
  uint64_t bin_begin() const { return bin_begin_; }
  uint64_t stream_begin() const { return range_[0][0]; }
  uint64_t bases_end() const { return range_[0][1]; }
  uint64_t splits_begin() const { return range_[1][0]; }
  uint64_t stream_end() const { return range_[1][1]; }

  // Known once the stream header arrived.
  bool has_header() const { return header_done_; }
  const std::vector<StreamDomain>& domains() const { return domains_; }
  // Model level: splits applied over every domain (the first level() of the model's split order),
  // 0 until every domain's base mesh arrived; and the declared total.
  std::size_t level() const { return level_; }
  std::size_t max_level() const { return max_level_; }
  // True once every base mesh arrived: the first drawable level.
  bool drawable() const { return header_done_ && bases_done_ == domains_.size(); }
  // Bumped whenever anything drawable changed (a base or a split applied). What changed since a
  // look at version v: each domain's wedges past the count seen then were appended (vertex buffers
  // only grow), and its primitives' faces lists changed where the new splits' corners point and
  // grew at their ends (StreamDomain::corners from the split count seen then says where).
  uint64_t version() const { return version_; }

  // The arrived part of domain d in container numbering: a valid ProgressiveMesh whose finest
  // level is the level reached (each primitive sized to what arrived). O(arrived).
  ProgressiveMesh snapshot(std::size_t d) const;
  // complete(): every domain as load_container() would give it (declared counts checked).
  Expected<std::vector<ProgressiveMesh>> domains_complete() const;

  // Container id of an arrival id of domain d, from the declared primitive sizes.
  uint32_t container_wedge(std::size_t d, uint32_t arrival) const;

 private:
  bool fail(const std::string& message);  // stop() with where the reader stood
  bool stop(const std::string& error);     // the first error stays; false
  void consume();
  bool take_glb_frame();
  bool take_record(std::size_t* length);
  void read_header(const uint8_t* p, std::size_t n);
  void read_base(const uint8_t* p, std::size_t n);
  void read_split(const uint8_t* p, std::size_t n);
  void locate_stream();

  Input input_;
  StreamLimits limits_;
  std::string error_;
  uint64_t received_ = 0, declared_size_ = 0;
  std::vector<uint8_t> pending_;  // arrived, not yet consumed (at most one record)
  std::size_t pending_pos_ = 0;
  uint64_t consumed_ = 0;         // file offset of pending_[pending_pos_]
  // GLB framing.
  int glb_stage_ = 0;             // 0 header, 1 JSON chunk, 2 BIN chunk header, 3 BIN data
  uint64_t json_length_ = 0;
  std::string json_;
  bool json_done_ = false;
  uint64_t bin_begin_ = 0;
  uint64_t range_[2][2] = {{0, 0}, {0, 0}};  // the stream's two parts, file offsets
  int part_ = 0;                             // the part being read (2: past both)
  bool in_stream_ = false, magic_done_ = false, splits_magic_ = false;
  // The stream.
  bool header_done_ = false;
  std::vector<StreamDomain> domains_;
  std::vector<uint8_t> flags_;  // per domain: which wedge fields its records hold
  std::size_t bases_done_ = 0;
  std::size_t level_ = 0, max_level_ = 0;
  uint64_t version_ = 0;
};

// The stream of a format 3.x container for `domains` (validated, errors in one unit), in two
// parts: the magic, the header and every base mesh; then every split in the model's split order
// (SplitOrder), each with the wedges it activates. Fed one after the other, a kSection reader
// gives `domains` back (lossless). Throws Failure on data the format cannot hold.
struct EncodedStream {
  std::vector<uint8_t> bases, splits;
};
EncodedStream encode_stream(const std::vector<ProgressiveMesh>& domains);

}  // namespace pm
