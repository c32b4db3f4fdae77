// The streamable container (format 3.0) and pm::StreamReader: the stream round-trips every field,
// every prefix of the file is the level a fully loaded LodState gives, and damaged, truncated,
// reordered or lying streams stop at their last valid level with an error.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <random>

#include "pm/build.h"
#include "pm/container.h"
#include "pm/gltf_import.h"
#include "pm/lod_state.h"
#include "pm/split_order.h"
#include "pm/stream_reader.h"
#include "test_data.h"

namespace pm {
namespace {

struct Streamed {
  Container full;               // the streamable file as load_container() reads it
  std::vector<uint8_t> bytes;   // the file
  std::vector<ProgressiveMesh> built;
  BuildResult result;
  Scene scene;
};

// `model` built (few poses: the stream, not the quality, is under test) and written streamable.
const Streamed& streamed(const std::string& model) {
  static std::map<std::string, Streamed> cache;
  auto it = cache.find(model);
  if (it != cache.end()) return it->second;
  Streamed s;
  auto scene = load_scene(model);
  if (!scene) throw std::runtime_error(scene.error().message);
  BuildOptions o;
  o.poses.frames_per_clip = 2;
  o.poses.extremes = 0;
  auto built = build_progressive_meshes(*scene, o);
  if (!built) throw std::runtime_error(built.error().message);
  // Under a name of this test process's own: ctest runs these tests in parallel processes, and
  // temp_path() removes what it names, so a shared file could vanish under another process that
  // is reading it (seen under the sanitizer pass).
  const std::string path = test::temp_path("stream." + std::to_string(::getpid()) + ".glb");
  WriteOptions wo;
  wo.streamable = true;
  auto written = write_container(*scene, *built, path, wo);
  if (!written) throw std::runtime_error(written.error().message);
  std::ifstream in(path, std::ios::binary);
  s.bytes.assign(std::istreambuf_iterator<char>(in), {});
  auto c = load_container(path);
  if (!c) throw std::runtime_error(c.error().message);
  s.full = std::move(*c);
  s.built = built->domains;
  s.result = *built;
  s.scene = std::move(*scene);
  return cache.emplace(model, std::move(s)).first->second;
}

void expect_same(const ProgressiveMesh& a, const ProgressiveMesh& b) {
  ASSERT_EQ(a.primitives.size(), b.primitives.size());
  for (std::size_t p = 0; p < a.primitives.size(); ++p) {
    const PmPrimitive &x = a.primitives[p], &y = b.primitives[p];
    EXPECT_EQ(std::tie(x.mesh, x.primitive, x.material, x.wedge_begin, x.wedge_count, x.base_wedges, x.face_begin, x.face_count, x.base_faces),
              std::tie(y.mesh, y.primitive, y.material, y.wedge_begin, y.wedge_count, y.base_wedges, y.face_begin, y.face_count, y.base_faces));
  }
  EXPECT_EQ(a.skin, b.skin);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.normals, b.normals);
  EXPECT_EQ(a.uvs, b.uvs);
  EXPECT_EQ(a.influence_sets, b.influence_sets);
  EXPECT_EQ(a.joints, b.joints);
  EXPECT_EQ(a.weights, b.weights);
  ASSERT_EQ(a.attributes.size(), b.attributes.size());
  for (std::size_t k = 0; k < a.attributes.size(); ++k) {
    EXPECT_EQ(a.attributes[k].name, b.attributes[k].name);
    EXPECT_EQ(a.attributes[k].values, b.attributes[k].values);
  }
  EXPECT_EQ(a.parent, b.parent);
  EXPECT_EQ(a.base_indices, b.base_indices);
  EXPECT_EQ(a.corner_offsets, b.corner_offsets);
  EXPECT_EQ(a.face_offsets, b.face_offsets);
  EXPECT_EQ(a.face_wedges, b.face_wedges);
  ASSERT_EQ(a.corners.size(), b.corners.size());
  for (std::size_t c = 0; c < a.corners.size(); ++c)
    EXPECT_EQ(std::tie(a.corners[c].corner, a.corners[c].coarse, a.corners[c].fine),
              std::tie(b.corners[c].corner, b.corners[c].coarse, b.corners[c].fine));
  EXPECT_EQ(a.errors, b.errors);
  EXPECT_EQ(a.costs, b.costs);
}

// The reader's faces of every domain, in container ids, against a LodState at the domain's level.
void expect_as_lod_state(const StreamReader& r, const std::vector<ProgressiveMesh>& full, const std::string& where) {
  if (!r.drawable()) return;
  ASSERT_EQ(r.domains().size(), full.size()) << where;
  const SplitOrder order(full);
  std::vector<std::size_t> levels;
  for (std::size_t d = 0; d < full.size(); ++d) {
    const StreamDomain& s = r.domains()[d];
    levels.push_back(s.level());
    LodState lod(full[d]);
    lod.set_level(s.level());
    for (std::size_t p = 0; p < s.primitives.size(); ++p) {
      const PmPrimitive& prim = full[d].primitives[p];
      ASSERT_EQ(s.faces[p].size(), 3 * std::size_t(lod.active_faces(p))) << where << " domain " << d << " primitive " << p;
      for (std::size_t c = 0; c < s.faces[p].size(); ++c) {
        const uint32_t w = r.container_wedge(d, s.faces[p][c]);
        ASSERT_EQ(w, lod.indices()[3 * prim.face_begin + c]) << where << " domain " << d << " corner " << c;
        ASSERT_EQ(s.positions[s.faces[p][c]], full[d].positions[w]) << where;
      }
    }
    auto valid = validate(r.snapshot(d));
    ASSERT_TRUE(valid.ok()) << where << ": " << valid.error().message;
  }
  // The levels reached are a model level: a prefix of the model's split order.
  EXPECT_EQ(order.domain_levels(r.level()), levels) << where;
}

// The file offsets of a streamable container's stream parts.
struct Parts {
  std::size_t begin, bases_end, splits_begin, end;
};
Parts parts(const Streamed& s) {
  StreamReader r;
  r.feed(s.bytes.data(), s.bytes.size());
  return {std::size_t(r.stream_begin()), std::size_t(r.bases_end()), std::size_t(r.splits_begin()), std::size_t(r.stream_end())};
}

const std::vector<std::string>& models() {
  static const std::vector<std::string> m = {test::asset("hand.glb"), test::asset("robot.glb"),
                                             test::test_model("Fox.glb"), test::test_model("BCN_Epileptic.glb")};
  return m;
}

TEST(Stream, RoundTripsEveryField) {
  for (const std::string& model : models()) {
    SCOPED_TRACE(model);
    const Streamed& s = streamed(model);
    ASSERT_EQ(s.full.domains.size(), s.built.size());
    for (std::size_t d = 0; d < s.built.size(); ++d) expect_same(s.full.domains[d], s.built[d]);
    // The scene's PM primitives hold every wedge again, as a 2.x container's reader gives them.
    for (const ProgressiveMesh& pm : s.full.domains)
      for (const PmPrimitive& p : pm.primitives)
        for (const Primitive& sp : s.full.scene.primitives)
          if (sp.mesh == p.mesh && sp.index == p.primitive) {
            EXPECT_EQ(sp.positions.size(), p.wedge_count);
          }
  }
}

TEST(Stream, EveryPrefixIsTheLevelALodStateGives) {
  for (const std::string& model : models()) {
    SCOPED_TRACE(model);
    const Streamed& s = streamed(model);
    std::mt19937 rng(7);
    std::vector<std::size_t> cuts;
    for (int k = 0; k <= 100; ++k) cuts.push_back(s.bytes.size() * std::size_t(k) / 100);
    for (int k = 0; k < 50; ++k) cuts.push_back(rng() % (s.bytes.size() + 1));
    std::size_t first_drawable = s.bytes.size() + 1;
    for (std::size_t cut : cuts) {
      StreamReader r;
      // Chunks of random sizes up to the cut.
      for (std::size_t at = 0; at < cut;) {
        const std::size_t n = std::min<std::size_t>(cut - at, 1 + rng() % 4096);
        ASSERT_TRUE(r.feed(s.bytes.data() + at, n)) << r.error();
        at += n;
      }
      expect_as_lod_state(r, s.full.domains, "cut " + std::to_string(cut));
      if (r.drawable()) first_drawable = std::min(first_drawable, cut);
      if (cut == s.bytes.size()) {
        EXPECT_TRUE(r.finish()) << r.error();
        auto done = r.domains_complete();
        ASSERT_TRUE(done.ok()) << done.error().message;
        for (std::size_t d = 0; d < done->size(); ++d) expect_same((*done)[d], s.full.domains[d]);
      } else if (cut < r.stream_end()) {
        EXPECT_FALSE(r.finish());
        EXPECT_NE(r.error().find("truncated"), std::string::npos) << r.error();
      }
    }
    // The first level is drawable once the base meshes arrived (the end of the stream's first
    // part), not a byte earlier; what it needs after the JSON (the head: skins and the meshes not
    // simplified; the base meshes) is at most 5% of the file. The JSON itself is the model's own
    // (animation channels, nodes), read first in any GLB.
    const Parts at = parts(s);
    StreamReader r;
    ASSERT_TRUE(r.feed(s.bytes.data(), at.bases_end - 1));
    EXPECT_FALSE(r.drawable());
    ASSERT_TRUE(r.feed(s.bytes.data() + at.bases_end - 1, 1));
    EXPECT_TRUE(r.drawable());
    EXPECT_LE(first_drawable, at.bases_end + s.bytes.size() / 100);
    EXPECT_LE(at.bases_end - (r.bin_begin() - 8), s.bytes.size() / 20)
        << "JSON " << r.bin_begin() - 28 << " bytes, head " << at.begin - r.bin_begin() << ", base meshes "
        << at.bases_end - at.begin << " of " << s.bytes.size();
    std::printf("%s: first level at byte %zu of %zu (%.1f%%; JSON %.1f%%)\n", model.c_str(), at.bases_end, s.bytes.size(),
                100.0 * double(at.bases_end) / double(s.bytes.size()), 100.0 * double(r.bin_begin() - 28) / double(s.bytes.size()));
  }
}

TEST(Stream, OneByteChunks) {
  const Streamed& s = streamed(test::asset("robot.glb"));
  StreamReader r;
  uint64_t version = 0;
  std::size_t checks = 0;
  for (std::size_t at = 0; at < s.bytes.size(); ++at) {
    ASSERT_TRUE(r.feed(s.bytes.data() + at, 1)) << r.error();
    if (r.version() != version && (r.level() % 97 == 0 || r.level() == r.max_level())) {
      expect_as_lod_state(r, s.full.domains, "byte " + std::to_string(at));
      ++checks;
    }
    version = r.version();
  }
  EXPECT_TRUE(r.finish()) << r.error();
  EXPECT_GT(checks, 5u);
  EXPECT_EQ(r.level(), r.max_level());
}

// The stream's two parts, one after the other (what a kSection reader is fed).
std::vector<uint8_t> section(const Streamed& s) {
  const Parts p = parts(s);
  std::vector<uint8_t> out(s.bytes.begin() + std::ptrdiff_t(p.begin), s.bytes.begin() + std::ptrdiff_t(p.bases_end));
  out.insert(out.end(), s.bytes.begin() + std::ptrdiff_t(p.splits_begin), s.bytes.begin() + std::ptrdiff_t(p.end));
  return out;
}

TEST(Stream, TruncatedAtEveryByteStopsAtItsLastLevel) {
  const Streamed& s = streamed(test::asset("robot.glb"));
  const std::vector<uint8_t> bytes = section(s);
  std::size_t last_level = 0;
  // Every byte of the header and the first records, then every 31st.
  for (std::size_t cut = 0; cut < bytes.size(); cut += cut < 4096 ? 1 : 31) {
    StreamReader r(StreamReader::Input::kSection);
    ASSERT_TRUE(r.feed(bytes.data(), cut)) << r.error();
    EXPECT_GE(r.level(), last_level);
    last_level = r.level();
    EXPECT_FALSE(r.finish());
    EXPECT_NE(r.error().find("truncated"), std::string::npos) << r.error();
    EXPECT_TRUE(!r.has_header() || r.level() < r.max_level());
  }
  EXPECT_GT(last_level, 0u);
}

// A GLB cut short says what it was cut inside and how much of that had arrived: the header (of 20
// bytes), the JSON chunk (of its length), or where the stream stopped (with the file's size and,
// once the stream's header is in, the level reached), never a parse offset that reads as the cut.
TEST(Stream, TruncatedGlbNamesWhatWasCutShort) {
  const Streamed& s = streamed(test::asset("robot.glb"));
  uint32_t json = 0, size = 0;
  std::memcpy(&size, s.bytes.data() + 8, 4);
  std::memcpy(&json, s.bytes.data() + 12, 4);
  ASSERT_EQ(size, s.bytes.size());
  const std::string file = "; the file is " + std::to_string(size) + " bytes";
  // A cut among the splits: past the stream's header, short of its last level.
  std::size_t late = 0;
  for (std::size_t cut = s.bytes.size() / 8; cut < s.bytes.size() && !late; cut += 997) {
    StreamReader r;
    r.feed(s.bytes.data(), cut);
    if (r.has_header() && r.level() > 0 && r.level() < r.max_level()) late = cut;
  }
  ASSERT_GT(late, 0u);
  for (const auto& [cut, want] : {std::pair<std::size_t, std::string>{12, "truncated inside the GLB header (12 of its 20 bytes arrived)"},
                                  {20 + json / 2, "truncated inside the JSON chunk (" + std::to_string(json / 2) + " of its " +
                                                      std::to_string(json) + " bytes arrived)" + file},
                                  {late, "truncated after " + std::to_string(late) + " bytes" + file + "; level "}}) {
    StreamReader r;
    ASSERT_TRUE(r.feed(s.bytes.data(), cut)) << r.error();
    EXPECT_FALSE(r.finish());
    EXPECT_EQ(r.error().rfind("stream: " + want, 0), 0u) << r.error();
    EXPECT_EQ(r.error().find("at byte"), std::string::npos) << r.error();
  }
}

// Feeds `bytes`; the reader must end failed or complete, never crash or accept a changed finest level.
void expect_contained(const std::vector<uint8_t>& bytes, const Streamed& s, const std::string& what) {
  StreamReader r;
  r.feed(bytes.data(), bytes.size());
  const bool complete = r.finish();
  EXPECT_EQ(complete, r.error().empty()) << what;
  if (complete) {
    auto done = r.domains_complete();
    if (done) {
      EXPECT_EQ(done->size(), s.full.domains.size()) << what;
    }
  } else {
    EXPECT_LE(r.level(), r.max_level()) << what;
    for (std::size_t d = 0; d < r.domains().size() && r.drawable(); ++d)
      EXPECT_TRUE(validate(r.snapshot(d)).ok()) << what;
  }
}

TEST(Stream, FlippedBytesFailOrStayValid) {
  const Streamed& s = streamed(test::asset("robot.glb"));
  const auto [begin, bases_end, splits_begin, end] = parts(s);
  (void)bases_end;
  (void)splits_begin;
  std::mt19937 rng(11);
  std::size_t failed = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::vector<uint8_t> bytes = s.bytes;
    const std::size_t at = begin + rng() % (end - begin);
    bytes[at] ^= uint8_t(1 + rng() % 255);
    StreamReader r;
    r.feed(bytes.data(), bytes.size());
    failed += !r.finish();
    expect_contained(bytes, s, "byte " + std::to_string(at) + " flipped");
  }
  // Most flips land in float data (positions, weights) that stays well formed; many must not.
  EXPECT_GT(failed, 40u);
}

TEST(Stream, ReorderedChunksFail) {
  const Streamed& s = streamed(test::asset("robot.glb"));
  const auto [stream_begin, bases_end, begin, end] = parts(s);
  (void)stream_begin;
  (void)bases_end;
  std::mt19937 rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<uint8_t> bytes = s.bytes;
    const std::size_t n = 64 + rng() % 512;
    const std::size_t a = begin + 64 + rng() % (end - begin - 2 * n - 64);
    const std::size_t b = a + n + rng() % (end - a - 2 * n);
    std::swap_ranges(bytes.begin() + std::ptrdiff_t(a), bytes.begin() + std::ptrdiff_t(a + n), bytes.begin() + std::ptrdiff_t(b));
    StreamReader r;
    r.feed(bytes.data(), bytes.size());
    EXPECT_FALSE(r.finish()) << "chunks at " << a << " and " << b << " swapped";
    EXPECT_FALSE(r.error().empty());
    expect_contained(bytes, s, "swapped");
  }
}

TEST(Stream, LyingLengthsWaitWithoutAllocating) {
  const Streamed& s = streamed(test::asset("robot.glb"));
  const std::vector<uint8_t> whole = section(s);
  // A record length of 2^28 - 1 right after the magic: the reader waits for bytes that never
  // come (memory stays what arrived), then says where it stopped.
  std::vector<uint8_t> bytes(whole.begin(), whole.begin() + 8);
  for (uint8_t b : {0xff, 0xff, 0xff, 0x7f}) bytes.push_back(b);
  bytes.resize(bytes.size() + 1000, 0);
  StreamReader r(StreamReader::Input::kSection);
  EXPECT_TRUE(r.feed(bytes.data(), bytes.size())) << r.error();
  EXPECT_FALSE(r.finish());
  EXPECT_NE(r.error().find("truncated before the stream header"), std::string::npos) << r.error();
  // Past the limit: refused at once.
  bytes[8 + 3] = 0xff;
  bytes.insert(bytes.begin() + 12, 0x7f);
  StreamReader big(StreamReader::Input::kSection);
  EXPECT_FALSE(big.feed(bytes.data(), bytes.size()));
  EXPECT_NE(big.error().find("record of"), std::string::npos) << big.error();
  // A GLB whose header declares more bytes than it has: the stream ends where the bytes do.
  std::vector<uint8_t> glb = s.bytes;
  const uint32_t lie = uint32_t(glb.size() * 4);
  std::memcpy(glb.data() + 8, &lie, 4);
  StreamReader g;
  g.feed(glb.data(), glb.size());
  EXPECT_TRUE(g.complete()) << g.error();  // the stream itself is whole
}

TEST(Stream, NotAStreamableFileIsNamed) {
  const std::string path = test::temp_path("arrays.glb");
  const Streamed& s = streamed(test::asset("hand.glb"));
  auto written = write_container(s.scene, s.result, path);
  ASSERT_TRUE(written.ok()) << written.error().message;
  std::ifstream in(path, std::ios::binary);
  const std::vector<uint8_t> bytes(std::istreambuf_iterator<char>(in), {});
  StreamReader reader;
  EXPECT_FALSE(reader.feed(bytes.data(), bytes.size()));
  EXPECT_NE(reader.error().find("is not streamable"), std::string::npos) << reader.error();
}

}  // namespace
}  // namespace pm
