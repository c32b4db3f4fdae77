// Progressive transmission, measured (docs/streaming.md): per model, the sizes of the input, the
// 2.3 container and the streamable one (stream parts, bytes per vertex split), the bytes and time
// to the first frame, and the error (RMS/B over held-out animation frames, pmeval's metric) against
// the bytes received for three deliveries of the same model:
//   stream    the streamable container read in order (pm::StreamReader on every prefix);
//   chain     an MSFT_lod chain (pmbuild --lods 0.05,0.1,0.25,0.5) delivered coarsest level first:
//             JSON, skins and animations, then each level's mesh whole, then the full detail;
//   download  the input file: nothing until its last byte.
// Usage: pm_stream_bench OUT_DIR RATE_BYTES_PER_S MODEL.glb...   (scripts/stream_bench.sh)
// Writes OUT_DIR/streaming.json and OUT_DIR/streaming.png, prints a table.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "eval/evaluate.h"
#include "eval/plot.h"
#include "pm/build.h"
#include "pm/container.h"
#include "pm/split_order.h"
#include "pm/stream_reader.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::vector<uint8_t> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

json glb_json(const std::vector<uint8_t>& b) {
  uint32_t n;
  std::memcpy(&n, b.data() + 12, 4);
  return json::parse(b.begin() + 20, b.begin() + 20 + n);
}

// Bytes of the views a mesh's primitives use (each accessor has its own view in skelpm's output).
std::size_t mesh_bytes(const json& doc, const json& mesh) {
  std::set<int> views;
  for (const json& p : mesh["primitives"]) {
    auto add = [&](int accessor) {
      const json& a = doc["accessors"][std::size_t(accessor)];
      if (a.contains("bufferView")) views.insert(a["bufferView"].get<int>());
    };
    for (auto& [name, a] : p["attributes"].items()) add(a.get<int>());
    if (p.contains("indices")) add(p["indices"].get<int>());
    if (p.contains("targets"))
      for (const json& t : p["targets"])
        for (auto& [name, a] : t.items()) add(a.get<int>());
  }
  std::size_t n = 0;
  for (int v : views) n += doc["bufferViews"][std::size_t(v)]["byteLength"].get<std::size_t>();
  return n;
}

// RMS/B (mean over held-out frames) of each model level of the streamable container.
std::map<std::size_t, double> errors_at(const std::string& original, const std::string& container,
                                        const std::set<std::size_t>& levels) {
  pm::eval::EvaluateOptions o;
  o.original = original;
  o.result = container;
  for (std::size_t l : levels) o.levels.push_back(long(l));
  o.frames = 4;
  o.samples = 4000;
  const pm::eval::Evaluation e = pm::eval::evaluate(o);
  std::map<std::size_t, double> out;
  for (const json& lj : e.figures["levels"]) {
    const json& f = lj.contains("frames") && lj["frames"]["count"].get<int>() > 0 ? lj["frames"]["mean"] : lj["bind"];
    out[lj["level"].get<std::size_t>()] = f["rms"].get<double>();
  }
  return out;
}

struct Curve {
  std::vector<double> bytes, error;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s OUT_DIR RATE_BYTES_PER_S MODEL.glb...\n", argv[0]);
    return 2;
  }
  try {
    const fs::path out = argv[1];
    const double rate = std::atof(argv[2]);
    fs::create_directories(out);
    json report = json::array();
    std::vector<pm::eval::Panel> panels;
    std::printf("%-14s %9s %9s %9s %9s %7s %8s %8s %11s %9s %10s %9s\n", "model", "input", "gltfpack", "2.3", "stream.",
                "splits", "B/split", "(2.3)", "1st frame", "(% file)", "t 1st [s]", "chain 1st");
    for (int i = 3; i < argc; ++i) {
      const std::string input = argv[i];
      const std::string name = fs::path(input).stem().string();
      auto scene = pm::load_scene(input);
      if (!scene) throw std::runtime_error(scene.error().message);
      auto built = pm::build_progressive_meshes(*scene, pm::BuildOptions{});
      if (!built) throw std::runtime_error(built.error().message);
      const std::string arrays = (out / (name + ".pm.glb")).string(), streamable = (out / (name + ".stream.glb")).string(),
                        chain = (out / (name + ".lods.glb")).string();
      pm::WriteOptions wo;
      if (auto w = pm::write_container(*scene, *built, arrays, wo); !w) throw std::runtime_error(w.error().message);
      wo.streamable = true;
      if (auto w = pm::write_container(*scene, *built, streamable, wo); !w) throw std::runtime_error(w.error().message);
      pm::WriteOptions lo;
      lo.lods = {0.5f, 0.25f, 0.1f, 0.05f};
      if (auto w = pm::write_container(*scene, *built, chain, lo); !w) throw std::runtime_error(w.error().message);

      const std::vector<uint8_t> bytes = read_file(streamable);
      const std::size_t input_size = fs::file_size(input), arrays_size = fs::file_size(arrays);
      pm::StreamReader whole;
      whole.feed(bytes.data(), bytes.size());
      if (!whole.finish()) throw std::runtime_error(whole.error());
      const std::size_t bases = whole.bases_end() - whole.stream_begin(), splits = whole.stream_end() - whole.splits_begin();
      const std::size_t split_count = whole.max_level();
      // The same splits in the 2.3 layout: corner triples and faces (12 bytes each), error, cost,
      // two offsets (4 bytes each), and each wedge they activate at full width (+ its parent).
      std::size_t arrays_split_bytes = 0;
      for (const pm::ProgressiveMesh& d : built->domains) {
        std::size_t stride = 12 + (d.normals.empty() ? 0 : 12) + (d.uvs.empty() ? 0 : 8) + 4;
        stride += std::size_t(d.influence_sets) * (4 * 1 + 16);
        for (const pm::VertexAttribute& a : d.attributes) stride += 4 * std::size_t(a.components);
        std::size_t base_wedges = 0;
        for (const pm::PmPrimitive& p : d.primitives) base_wedges += p.base_wedges;
        arrays_split_bytes += 12 * d.corners.size() + 4 * d.face_wedges.size() + 16 * d.vsplit_count() +
                              (d.wedge_count() - base_wedges) * stride;
      }
      // gltfpack -cc (meshopt compression, the smallest glTF a user would otherwise ship).
      const std::string packed = (out / (name + ".gltfpack-cc.glb")).string();
      const std::string command = "gltfpack -cc -i '" + input + "' -o '" + packed + "' >/dev/null 2>&1";
      const std::size_t packed_size = std::system(command.c_str()) == 0 ? fs::file_size(packed) : 0;

      // The stream: the level every prefix holds, at about 60 byte counts from the first frame on.
      std::vector<std::size_t> cuts;
      const double first = double(whole.bases_end()), last = double(whole.stream_end());
      for (int k = 0; k <= 60; ++k) cuts.push_back(std::size_t(first * std::pow(last / first, k / 60.0)));
      cuts.push_back(bytes.size());
      std::vector<std::size_t> stream_levels;
      {
        pm::StreamReader r;
        std::size_t fed = 0;
        for (std::size_t c : cuts) {
          c = std::min(c, bytes.size());
          r.feed(bytes.data() + fed, c - fed);
          fed = c;
          stream_levels.push_back(r.level());
        }
      }
      // The chain: its JSON and the data before the meshes, then each LOD mesh, coarsest first,
      // then the finest level (the streamable file's PM primitives: the model at full detail).
      const std::vector<uint8_t> chain_bytes = read_file(chain);
      const json cdoc = glb_json(chain_bytes);
      uint32_t chain_json;
      std::memcpy(&chain_json, chain_bytes.data() + 12, 4);
      const json sdoc = glb_json(bytes);
      std::size_t finest = 0;
      std::vector<std::pair<int, std::size_t>> lod_meshes;  // (k, bytes)
      for (const json& m : cdoc["meshes"]) {
        const std::string mn = m.value("name", "");
        const std::size_t at = mn.rfind("_LOD");
        if (at != std::string::npos) lod_meshes.push_back({std::atoi(mn.c_str() + at + 4), mesh_bytes(cdoc, m)});
      }
      for (const json& m : sdoc["meshes"]) finest += mesh_bytes(sdoc, m);
      const pm::SplitOrder order(built->domains);
      const std::vector<float> fractions = {0.05f, 0.1f, 0.25f, 0.5f};  // coarsest first
      std::size_t head = 28 + chain_json + (whole.stream_begin() - whole.bin_begin()) + (whole.splits_begin() - whole.bases_end());
      std::vector<std::size_t> chain_cut, chain_level;
      for (std::size_t k = 0; k < fractions.size(); ++k) {
        std::size_t mb = 0;  // LOD meshes are numbered finest first (LOD1 = 0.5)
        for (auto& [lk, b] : lod_meshes)
          if (lk == int(fractions.size() - k)) mb += b;
        head += mb;
        chain_cut.push_back(head);
        chain_level.push_back(order.level_with_fraction(fractions[k]));
      }
      chain_cut.push_back(head + finest);
      chain_level.push_back(order.max_level());

      std::set<std::size_t> levels(stream_levels.begin(), stream_levels.end());
      levels.insert(chain_level.begin(), chain_level.end());
      const std::map<std::size_t, double> err = errors_at(input, streamable, levels);

      Curve s, c;
      for (std::size_t k = 0; k < cuts.size(); ++k) {
        s.bytes.push_back(double(std::min(cuts[k], bytes.size())));
        s.error.push_back(err.at(stream_levels[k]));
      }
      for (std::size_t k = 0; k < chain_cut.size(); ++k) {
        // A step: each level holds until the next arrived.
        if (k > 0) {
          c.bytes.push_back(double(chain_cut[k]) - 1);
          c.error.push_back(err.at(chain_level[k - 1]));
        }
        c.bytes.push_back(double(chain_cut[k]));
        c.error.push_back(err.at(chain_level[k]));
      }
      // At every byte count where both show something, the stream's error against the chain's.
      std::size_t lower = 0, compared = 0;
      for (std::size_t k = 0; k < s.bytes.size(); ++k) {
        double chain_error = -1;
        for (std::size_t j = 0; j < chain_cut.size(); ++j)
          if (double(chain_cut[j]) <= s.bytes[k]) chain_error = err.at(chain_level[j]);
        if (chain_error < 0) continue;
        ++compared;
        lower += s.error[k] <= chain_error;
      }
      json m = {{"model", name},
                {"input_bytes", input_size},
                {"container_2_3_bytes", arrays_size},
                {"streamable_bytes", bytes.size()},
                {"json_bytes", whole.bin_begin() - 28},
                {"head_bytes", whole.stream_begin() - whole.bin_begin()},
                {"base_bytes", bases},
                {"animation_bytes", whole.splits_begin() - whole.bases_end()},
                {"split_bytes", splits},
                {"finest_bytes", finest},
                {"vsplits", split_count},
                {"bytes_per_vsplit", split_count ? double(splits) / double(split_count) : 0.0},
                {"bytes_per_vsplit_2_3_layout", split_count ? double(arrays_split_bytes) / double(split_count) : 0.0},
                {"gltfpack_cc_bytes", packed_size},
                {"first_frame_bytes", whole.bases_end()},
                {"first_frame_seconds", double(whole.bases_end()) / rate},
                {"chain_first_frame_bytes", chain_cut[0]},
                {"stream_lower_or_equal", lower},
                {"compared", compared},
                {"stream", {{"bytes", s.bytes}, {"rms_b", s.error}}},
                {"chain", {{"bytes", c.bytes}, {"rms_b", c.error}}},
                {"download_bytes", input_size}};
      report.push_back(m);
      std::printf("%-14s %9zu %9zu %9zu %9zu %7zu %8.1f %8.1f %11zu %8.1f%% %10.3f %9zu   stream <= chain at %zu of %zu byte counts\n",
                  name.c_str(), input_size, packed_size, arrays_size, bytes.size(), split_count,
                  split_count ? double(splits) / double(split_count) : 0.0,
                  split_count ? double(arrays_split_bytes) / double(split_count) : 0.0, std::size_t(whole.bases_end()),
                  100.0 * double(whole.bases_end()) / double(bytes.size()), double(whole.bases_end()) / rate, chain_cut[0],
                  lower, compared);
      std::fflush(stdout);

      pm::eval::Panel p;
      p.title = name;
      p.x_label = "bytes received";
      p.y_label = "RMS/B";
      p.series.push_back({"stream (--streamable)", s.bytes, s.error, 0x1f77b4, false});
      p.series.push_back({"MSFT_lod chain, coarsest first", c.bytes, c.error, 0xd62728, false});
      const double y_lo = *std::min_element(s.error.begin(), s.error.end()), y_hi = *std::max_element(s.error.begin(), s.error.end());
      p.series.push_back({"full download: nothing before", {double(input_size), double(input_size)}, {y_lo, y_hi}, 0x555555, true});
      panels.push_back(std::move(p));
    }
    std::ofstream(out / "streaming.json") << report.dump(1) << "\n";
    std::string error;
    if (!pm::eval::write_chart_png((out / "streaming.png").string(), panels, 3, 420, 300, &error))
      throw std::runtime_error(error);
    std::printf("wrote %s and %s\n", (out / "streaming.json").c_str(), (out / "streaming.png").c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pm_stream_bench: %s\n", e.what());
    return 1;
  }
}
