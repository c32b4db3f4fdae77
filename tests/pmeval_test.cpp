// pmeval, the evaluation CLI: zero for identical inputs, training frames of a container held out,
// levels scored, a renamed joint refused with a clear error.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "test_data.h"

namespace pm::test {
namespace {

using nlohmann::json;

std::string pmeval() {
  const std::string path = PM_PMEVAL;
  if (!std::filesystem::exists(path)) {
    ADD_FAILURE() << "missing " << path << ": build the pmeval target (cmake --build BUILD)";
    throw std::runtime_error("missing pmeval");
  }
  return path;
}

std::string pmbuild() { return PM_PMBUILD; }

json read_json(const std::string& path) {
  std::ifstream f(path);
  return json::parse(f);
}

std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

// A copy of the .glb at `in` with the JSON chunk edited by `edit`.
template <class Edit>
void edit_glb(const std::string& in, const std::string& out, Edit edit) {
  const std::string bytes = read_file(in);
  ASSERT_GE(bytes.size(), 20u);
  ASSERT_EQ(bytes.compare(0, 4, "glTF"), 0);
  uint32_t length = 0;
  std::memcpy(&length, bytes.data() + 12, 4);
  json j = json::parse(bytes.substr(20, length));
  edit(j);
  std::string text = j.dump();
  while (text.size() % 4) text += ' ';
  const std::string rest = bytes.substr(20 + length);  // the BIN chunk, as it was
  const auto put32 = [](std::string& s, uint32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); };
  std::string glb = "glTF";
  put32(glb, 2);
  put32(glb, uint32_t(12 + 8 + text.size() + rest.size()));
  put32(glb, uint32_t(text.size()));
  glb += "JSON";
  glb += text;
  glb += rest;
  std::ofstream(out, std::ios::binary) << glb;
}

TEST(Pmeval, IdenticalInputsScoreZero) {
  const std::string hand = asset("hand.glb");
  const std::string out = temp_path("pmeval_same.json");
  std::string log;
  ASSERT_EQ(run_command(pmeval() + " '" + hand + "' '" + hand + "' --frames 2 --random 2 --samples 2000 --json '" +
                            out + "'",
                        &log),
            0)
      << log;
  EXPECT_NE(log.find("held-out frames"), std::string::npos) << log;
  const json j = read_json(out);
  ASSERT_EQ(j["levels"].size(), 1u);
  const json& l = j["levels"][0];
  EXPECT_EQ(l["triangles"], 5520);
  EXPECT_EQ(l["frames"]["count"], 6);  // 2 frames x 3 clips
  EXPECT_EQ(l["random"]["count"], 2);
  EXPECT_LT(l["bind"]["rms"].get<double>(), 1e-12);
  EXPECT_LT(l["bind"]["hausdorff"].get<double>(), 1e-12);
  for (const char* group : {"frames", "random"})
    for (const char* m : {"eq3", "rms", "hausdorff"}) EXPECT_LT(l[group]["max"][m].get<double>(), 1e-12) << group << m;
}

TEST(Pmeval, ContainerLevelsAndHeldOutFrames) {
  const std::string hand = asset("hand.glb");
  const std::string pm = temp_path("pmeval_hand_k4.glb");
  std::string log;
  // K = 4 training frames per clip at (j + 1/2) / 4 meet pmeval's grid (i + 1/4) / 10 at i = 1 and 6.
  ASSERT_EQ(run_command(pmbuild() + " -q -i '" + hand + "' -o '" + pm + "' --frames 4", &log), 0) << log;
  const std::string out = temp_path("pmeval_hand_k4.json");
  ASSERT_EQ(run_command(pmeval() + " '" + hand + "' '" + pm + "' --ratios 1,0.25 --samples 3000 --json '" + out + "'",
                        &log),
            0)
      << log;
  const json j = read_json(out);
  EXPECT_TRUE(j["container"].get<bool>());
  EXPECT_EQ(j["training_frames"].size(), 12u);  // 4 per clip x 3 clips
  ASSERT_EQ(j["levels"].size(), 2u);
  const json& finest = j["levels"][0];
  const json& quarter = j["levels"][1];
  EXPECT_EQ(finest["triangles"], 5520);
  EXPECT_EQ(finest["frames"]["count"], 24) << "2 of each clip's 10 frames are training frames";
  for (const json& f : finest["frames"]["per_pose"]) {
    const double t = f["time"].get<double>();
    EXPECT_GT(std::abs(t - 0.25), 1e-4);  // the clips run 0 .. 2 s: not the trained 0.25, 1.25
    EXPECT_GT(std::abs(t - 1.25), 1e-4);
  }
  // The finest level is the input (weights renormalised: float rounding only).
  EXPECT_LT(finest["bind"]["rms"].get<double>(), 1e-9);
  EXPECT_LT(finest["frames"]["max"]["rms"].get<double>(), 1e-6);
  EXPECT_GE(quarter["triangles"].get<int>(), 1380);
  EXPECT_LT(quarter["triangles"].get<int>(), 1400);
  EXPECT_GT(quarter["frames"]["mean"]["rms"].get<double>(), 1e-5);
  EXPECT_GE(quarter["frames"]["max"]["rms"].get<double>(), quarter["frames"]["mean"]["rms"].get<double>());
  EXPECT_GE(quarter["frames"]["max"]["hausdorff"].get<double>(), quarter["frames"]["max"]["rms"].get<double>());

  // Levels by number and by triangle count; a level past the end is an error.
  ASSERT_EQ(run_command(pmeval() + " '" + hand + "' '" + pm + "' --levels 0 --tris 100 --samples 100", &log), 1);
  ASSERT_EQ(run_command(pmeval() + " '" + hand + "' '" + pm + "' --levels 0,10 --bind --samples 500 --json '" + out +
                            "'",
                        &log),
            0)
      << log;
  EXPECT_EQ(read_json(out)["levels"].size(), 2u);
  EXPECT_EQ(run_command(pmeval() + " '" + hand + "' '" + pm + "' --levels 99999999 --samples 100", &log), 1);
  EXPECT_NE(log.find("not a level"), std::string::npos) << log;
}

TEST(Pmeval, SingleLevelOutputScoresLikeTheContainerLevel) {
  const std::string hand = asset("hand.glb");
  const std::string pm = temp_path("pmeval_hand.glb"), lod = temp_path("pmeval_hand_25.glb");
  std::string log;
  ASSERT_EQ(run_command(pmbuild() + " -q -i '" + hand + "' -o '" + pm + "'", &log), 0) << log;
  ASSERT_EQ(run_command(pmbuild() + " -q -i '" + hand + "' -o '" + lod + "' --ratio 0.25", &log), 0) << log;
  const std::string a = temp_path("pmeval_a.json"), b = temp_path("pmeval_b.json");
  ASSERT_EQ(run_command(pmeval() + " '" + hand + "' '" + pm + "' --ratios 0.25 --frames 3 --samples 3000 --json '" + a +
                            "'",
                        &log),
            0)
      << log;
  ASSERT_EQ(run_command(pmeval() + " '" + hand + "' '" + lod + "' --frames 3 --samples 3000 --json '" + b + "'", &log),
            0)
      << log;
  const json la = read_json(a)["levels"][0], lb = read_json(b)["levels"][0];
  EXPECT_EQ(la["triangles"], lb["triangles"]);
  EXPECT_NEAR(la["frames"]["mean"]["rms"].get<double>(), lb["frames"]["mean"]["rms"].get<double>(),
              1e-3 * la["frames"]["mean"]["rms"].get<double>());
  // --levels does not apply to a plain glTF.
  EXPECT_EQ(run_command(pmeval() + " '" + hand + "' '" + lod + "' --levels 3", &log), 1);
  EXPECT_NE(log.find("not a progressive-mesh container"), std::string::npos) << log;
}

TEST(Pmeval, RenamedJointIsAClearError) {
  const std::string hand = asset("hand.glb");
  const std::string renamed = temp_path("pmeval_renamed.glb");
  std::string old_name;
  edit_glb(hand, renamed, [&](json& j) {
    const int node = j["skins"][0]["joints"][3].get<int>();
    old_name = j["nodes"][node]["name"].get<std::string>();
    j["nodes"][node]["name"] = "no_such_bone";
  });
  ASSERT_FALSE(old_name.empty());
  std::string log;
  EXPECT_EQ(run_command(pmeval() + " '" + hand + "' '" + renamed + "' --frames 1 --samples 100", &log), 1) << log;
  EXPECT_NE(log.find("no node named 'no_such_bone'"), std::string::npos) << log;
  EXPECT_NE(log.find("joint 3 of skin 0"), std::string::npos) << log;
  // The other way round, ORIGINAL lacks the node RESULT's joint 3 names.
  EXPECT_EQ(run_command(pmeval() + " '" + renamed + "' '" + hand + "' --frames 1 --samples 100", &log), 1) << log;
  EXPECT_NE(log.find("no node named '" + old_name + "'"), std::string::npos) << log;
}

TEST(Pmeval, CompareWritesTableJsonAndCharts) {
  const std::string hand = asset("hand.glb");
  const std::string dir = temp_path("pmeval_compare");
  std::string log;
  ASSERT_EQ(run_command(pmeval() + " --compare '" + hand + "' --fractions 0.25 --frames 1 --random 1 --samples 500 " +
                            "--out-dir '" + dir + "' -q",
                        &log),
            0)
      << log;
  const json j = read_json(dir + "/compare.json");
  ASSERT_EQ(j["models"].size(), 1u);
  // skelpm x 5 settings, meshopt x 2, OpenMesh, gltfpack: one row each at the one fraction.
  EXPECT_EQ(j["models"][0]["results"].size(), 9u);
  for (const json& r : j["models"][0]["results"]) {
    EXPECT_GT(r["triangles"].get<int>(), 0) << r["method"];
    EXPECT_LT(r["triangles"].get<int>(), 5520) << r["method"];
    EXPECT_GT(r["frames"]["mean"]["rms"].get<double>(), 0.0) << r["method"];
  }
  const std::string md = read_file(dir + "/compare.md");
  EXPECT_NE(md.find("| 25% | "), std::string::npos) << md;
  for (const char* png : {"/compare.png", "/compare_random.png"}) {
    const std::string bytes = read_file(dir + png);
    ASSERT_GT(bytes.size(), 1000u) << png;
    EXPECT_EQ(bytes.substr(1, 3), "PNG") << png;
  }
  EXPECT_EQ(run_command(pmeval() + " --compare", &log), 1);
}

TEST(Pmeval, BadOptionAndMissingFileExitOne) {
  std::string log;
  EXPECT_EQ(run_command(pmeval() + " --no-such-option", &log), 1);
  EXPECT_NE(log.find("pmeval -h"), std::string::npos) << log;
  const std::string hand = asset("hand.glb");
  EXPECT_EQ(run_command(pmeval() + " '" + hand + "' /nonexistent/x.glb", &log), 1);
  EXPECT_EQ(run_command(pmeval() + " -h", &log), 0);
  EXPECT_NE(log.find("--levels"), std::string::npos) << log;
}

}  // namespace
}  // namespace pm::test
