// pmbuild as a user runs it: every real model in, outputs the Khronos validator accepts with zero
// errors, one summary line, a report, clear errors with exit status 1.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "pm/container.h"
#include "test_data.h"

namespace fs = std::filesystem;

namespace pm {
namespace {

int pmbuild(const std::string& args, std::string* out) { return test::run_command(std::string("'") + PM_PMBUILD + "' " + args, out); }

nlohmann::json validate(const std::string& path) {
  std::string log;
  test::run_command("'" PM_SOURCE_DIR "/scripts/validate_gltf.sh' '" + path + "'", &log);
  auto j = nlohmann::json::parse(log.substr(log.find('{')), nullptr, false);
  if (j.is_discarded()) ADD_FAILURE() << path << ": validator printed " << log;
  return j;
}

void expect_validator_clean(const std::string& path) {
  nlohmann::json j = validate(path);
  EXPECT_EQ(j.value("numErrors", -1), 0) << path << ": " << j.dump();
}

// Zero errors, or only errors the input has itself that are not ours to fix (an image file the
// input names but does not ship); weight sums are ours to fix.
void expect_no_new_errors(const std::string& input, const std::string& output) {
  nlohmann::json in = validate(input), out = validate(output);
  if (out.value("numErrors", -1) == 0) return;
  std::string in_errors = in["errors"].dump();
  for (const auto& e : out["errors"]) {
    std::string code = e.get<std::string>().substr(0, e.get<std::string>().find(' '));
    EXPECT_TRUE(code == "IO_ERROR" && in_errors.find(code) != std::string::npos)
        << output << " has an error its input " << input << " lacks: " << e;
  }
}

std::vector<std::string> real_models() {
  return {test::asset("hand.glb"), test::test_model("Fox.glb"), test::test_model("BCN_Epileptic.glb"),
          test::test_model("Testwuson.glb"), test::assimp_model("FBX/animation_with_skeleton.fbx"),
          test::assimp_model("SMD/WusonSMD.smd")};
}

// BCN_Epileptic and Testwuson carry weight-sum errors of their own; the outputs have none.
// WusonSMD names an image file (default.bmp) that assimp's conversion does not ship.
TEST(Cli, EveryRealModelGivesValidatorCleanOutputs) {
  for (const std::string& in : real_models()) {
    SCOPED_TRACE(in);
    const std::string stem = fs::path(in).stem().string();
    const std::string pm_out = test::temp_path(stem + ".pm.glb"), lod_out = test::temp_path(stem + ".lods.glb"),
                      one_out = test::temp_path(stem + ".r25.glb");
    std::string log;
    ASSERT_EQ(pmbuild("-i '" + in + "' -o '" + pm_out + "'", &log), 0) << log;
    expect_no_new_errors(in, pm_out);
    ASSERT_EQ(pmbuild("-i '" + in + "' -o '" + lod_out + "' --lods 0.5,0.25,0.1 -q", &log), 0) << log;
    expect_no_new_errors(in, lod_out);
    ASSERT_EQ(pmbuild("-i '" + in + "' -o '" + one_out + "' --ratio 0.25 -q", &log), 0) << log;
    expect_no_new_errors(in, one_out);
    EXPECT_LT(fs::file_size(one_out), fs::file_size(pm_out));
    // The streamable layout: as valid, smaller, and the same progressive meshes.
    const std::string stream_out = test::temp_path(stem + ".stream.glb");
    ASSERT_EQ(pmbuild("-i '" + in + "' -o '" + stream_out + "' --streamable -q", &log), 0) << log;
    expect_no_new_errors(in, stream_out);
    EXPECT_LT(fs::file_size(stream_out), fs::file_size(pm_out));
    auto arrays = load_container(pm_out), streamed = load_container(stream_out);
    ASSERT_TRUE(arrays.ok() && streamed.ok());
    ASSERT_EQ(arrays->domains.size(), streamed->domains.size());
    for (std::size_t d = 0; d < arrays->domains.size(); ++d) {
      EXPECT_EQ(arrays->domains[d].positions, streamed->domains[d].positions);
      EXPECT_EQ(arrays->domains[d].face_wedges, streamed->domains[d].face_wedges);
      EXPECT_EQ(arrays->domains[d].errors, streamed->domains[d].errors);
    }
  }
}

TEST(Cli, SummaryLineAndReport) {
  const std::string out = test::temp_path("hand_cli.glb"), report = test::temp_path("hand_cli.json");
  std::string log;
  ASSERT_EQ(pmbuild("-i '" + test::asset("hand.glb") + "' -o '" + out + "' --report '" + report + "'", &log), 0) << log;
  // One line: triangles in and out, poses, levels, milliseconds.
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1) << log;
  EXPECT_NE(log.find("5520 -> 5520 triangles"), std::string::npos) << log;
  EXPECT_NE(log.find("poses (bind + 8 frames"), std::string::npos) << log;
  EXPECT_NE(log.find(" ms"), std::string::npos) << log;
  std::ifstream f(report);
  nlohmann::json j = nlohmann::json::parse(f);
  const auto& levels = j["domains"][0]["levels"];
  ASSERT_GT(levels.size(), 1000u);
  EXPECT_EQ(levels.back()["triangles"], 5520);
  EXPECT_EQ(levels.back()["error"], 0.0);
  for (std::size_t i = 1; i < levels.size(); ++i) {
    ASSERT_GE(levels[i]["triangles"].get<int>(), levels[i - 1]["triangles"].get<int>());
    ASSERT_LE(levels[i]["error"].get<double>(), levels[i - 1]["error"].get<double>());
  }
}

TEST(Cli, TargetTrianglesWritesThatLevel) {
  const std::string out = test::temp_path("hand_t1000.glb");
  std::string log;
  ASSERT_EQ(pmbuild("-i '" + test::asset("hand.glb") + "' -o '" + out + "' --target-tris 1000", &log), 0) << log;
  EXPECT_NE(log.find("5520 -> 1000 triangles"), std::string::npos) << log;
  expect_validator_clean(out);
}

TEST(Cli, HelpAndBadOptions) {
  std::string log;
  EXPECT_EQ(pmbuild("-h", &log), 0);
  for (const char* flag : {"--weights", "--placement", "--combine", "--extremes", "--frames", "--lods", "--ratio",
                           "--target-tris", "--report", "--bind-only"})
    EXPECT_NE(log.find(flag), std::string::npos) << flag;

  const std::string out = test::temp_path("never.glb");
  const std::string in = "-i '" + test::asset("hand.glb") + "' -o '" + out + "' ";
  struct Case {
    std::string args, message;
  };
  for (const Case& c : std::vector<Case>{
           {"--frobnicate", "frobnicate"},
           {"--weights sideways", "sideways"},
           {"--ratio 2", "--ratio"},
           {"--lods 0.5,abc", "--lods wants fractions"},
           {"--ratio 0.5 --target-tris 10", "excludes"},
       }) {
    SCOPED_TRACE(c.args);
    EXPECT_EQ(pmbuild(in + c.args, &log), 1) << log;
    EXPECT_NE(log.find(c.message), std::string::npos) << log;
    EXPECT_FALSE(fs::exists(out));
  }
  EXPECT_EQ(pmbuild("-o '" + out + "'", &log), 1) << log;
  EXPECT_NE(log.find("--input"), std::string::npos) << log;
}

TEST(Cli, MissingOrUnwritableFilesFailCleanly) {
  std::string log;
  const std::string out = test::temp_path("missing_in.glb");
  EXPECT_EQ(pmbuild("-i /nonexistent/model.glb -o '" + out + "'", &log), 1) << log;
  EXPECT_NE(log.find("/nonexistent/model.glb"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(pmbuild("-i '" + test::asset("hand.glb") + "' -o /nonexistent/dir/out.glb", &log), 1) << log;
  EXPECT_NE(log.find("/nonexistent/dir/out.glb"), std::string::npos) << log;
}

// Batch mode: a folder (or a list) of inputs into an output folder, one bad file not stopping
// the others, a summary naming it, exit 1; a second run skips what is up to date, and rebuilds
// what changed: a newer input, other options.
TEST(Cli, BatchBuildsAFolderAndSkipsWhatIsUpToDate) {
  const std::string in = test::temp_path("batch_in"), out = test::temp_path("batch_out");
  fs::create_directories(in);
  fs::copy_file(test::test_model("Fox.glb"), in + "/Fox.glb");
  fs::copy_file(test::asset("hand.glb"), in + "/hand.glb");
  std::ofstream(in + "/broken.glb") << "not a model";
  std::ofstream(in + "/notes.txt") << "not an input";
  std::string log;
  EXPECT_EQ(pmbuild("-i '" + in + "' -o '" + out + "'", &log), 1) << log;
  EXPECT_NE(log.find("3 file(s): 2 built, 0 up to date, 1 failed"), std::string::npos) << log;
  EXPECT_NE(log.find("broken.glb: not a glTF file"), std::string::npos) << log;
  EXPECT_TRUE(fs::exists(out + "/Fox.glb") && fs::exists(out + "/hand.glb"));
  EXPECT_FALSE(fs::exists(out + "/broken.glb"));
  expect_validator_clean(out + "/Fox.glb");
  const auto built = fs::last_write_time(out + "/hand.glb");

  fs::remove(in + "/broken.glb");
  EXPECT_EQ(pmbuild("-i '" + in + "' -o '" + out + "'", &log), 0) << log;
  EXPECT_NE(log.find("2 file(s): 0 built, 2 up to date, 0 failed"), std::string::npos) << log;
  EXPECT_EQ(fs::last_write_time(out + "/hand.glb"), built);

  fs::last_write_time(in + "/Fox.glb", fs::file_time_type::clock::now() + std::chrono::seconds(5));
  EXPECT_EQ(pmbuild("-i '" + in + "' -o '" + out + "' --threads 2", &log), 0) << log;
  EXPECT_NE(log.find("2 file(s): 1 built, 1 up to date"), std::string::npos) << log;

  EXPECT_EQ(pmbuild("-i '" + in + "' -o '" + out + "' --frames 4", &log), 0) << log;
  EXPECT_NE(log.find("2 file(s): 2 built, 0 up to date"), std::string::npos) << log;

  // A list file, with a missing input among real ones.
  const std::string list = test::temp_path("batch_list.txt");
  std::ofstream(list) << "# inputs\n" << in << "/hand.glb\n\n" << in << "/missing.glb\n";
  EXPECT_EQ(pmbuild("--list '" + list + "' -o '" + out + "' --frames 4", &log), 1) << log;
  EXPECT_NE(log.find("2 file(s): 0 built, 1 up to date, 1 failed"), std::string::npos) << log;
  EXPECT_NE(log.find("missing.glb"), std::string::npos) << log;
  EXPECT_EQ(pmbuild("-i '" + in + "' -o '" + out + "' --report r.json", &log), 1) << log;
  EXPECT_NE(log.find("--report takes a single input"), std::string::npos) << log;
}

// The manifest records which builder made each output: an entry from another pmbuild version or
// container format (or from a pmbuild that recorded none) is rebuilt, the others are skipped.
TEST(Cli, BatchRebuildsWhatAnotherBuilderMade) {
  const std::string in = test::temp_path("batch_builder_in"), out = test::temp_path("batch_builder_out");
  fs::create_directories(in);
  fs::copy_file(test::asset("hand.glb"), in + "/hand.glb");
  fs::copy_file(test::test_model("Fox.glb"), in + "/Fox.glb");
  std::string log;
  ASSERT_EQ(pmbuild("-i '" + in + "' -o '" + out + "'", &log), 0) << log;
  const std::string manifest_path = out + "/pmbuild-manifest.json";
  auto read_manifest = [&] { return nlohmann::json::parse(std::ifstream(manifest_path)); };
  nlohmann::json manifest = read_manifest();
  const std::string builder = manifest["hand.glb"].value("builder", "");
  EXPECT_NE(builder.find("container format " + std::to_string(kFormatMajor) + "." + std::to_string(kFormatMinor)),
            std::string::npos) << builder;
  EXPECT_EQ(manifest["Fox.glb"].value("builder", ""), builder);

  auto rewrite = [&](const std::function<void(nlohmann::json&)>& change) {
    nlohmann::json j = read_manifest();
    change(j);
    std::ofstream(manifest_path) << j.dump(1);
  };
  rewrite([](nlohmann::json& j) { j["hand.glb"]["builder"] = "pmbuild 0.0.1, container format 1.0"; });
  EXPECT_EQ(pmbuild("-i '" + in + "' -o '" + out + "'", &log), 0) << log;
  EXPECT_NE(log.find("2 file(s): 1 built, 1 up to date"), std::string::npos) << log;
  EXPECT_EQ(read_manifest()["hand.glb"].value("builder", ""), builder);

  rewrite([](nlohmann::json& j) { j["Fox.glb"].erase("builder"); });
  EXPECT_EQ(pmbuild("-i '" + in + "' -o '" + out + "'", &log), 0) << log;
  EXPECT_NE(log.find("2 file(s): 1 built, 1 up to date"), std::string::npos) << log;
  EXPECT_EQ(pmbuild("-i '" + in + "' -o '" + out + "'", &log), 0) << log;
  EXPECT_NE(log.find("2 file(s): 0 built, 2 up to date"), std::string::npos) << log;
}

// The same version string from another executable (here the same one with a byte appended, as a
// rebuild from changed code would give) rebuilds every file: its manifest records a digest of it.
TEST(Cli, BatchRebuildsWhatAnotherExecutableMade) {
  const std::string in = test::temp_path("batch_binary_in"), out = test::temp_path("batch_binary_out");
  const std::string other = test::temp_path("pmbuild-other");
  fs::create_directories(in);
  fs::copy_file(test::asset("hand.glb"), in + "/hand.glb");
  fs::copy_file(test::test_model("Fox.glb"), in + "/Fox.glb");
  fs::copy_file(PM_PMBUILD, other, fs::copy_options::overwrite_existing);
  std::ofstream(other, std::ios::app | std::ios::binary) << '\n';
  std::string log;
  ASSERT_EQ(pmbuild("-i '" + in + "' -o '" + out + "'", &log), 0) << log;
  ASSERT_EQ(pmbuild("-i '" + in + "' -o '" + out + "'", &log), 0) << log;
  EXPECT_NE(log.find("2 file(s): 0 built, 2 up to date"), std::string::npos) << log;
  const std::string run_other = "'" + other + "' -i '" + in + "' -o '" + out + "'";
  ASSERT_EQ(test::run_command(run_other, &log), 0) << log;
  EXPECT_NE(log.find("2 file(s): 2 built, 0 up to date"), std::string::npos) << log;
  ASSERT_EQ(test::run_command(run_other, &log), 0) << log;
  EXPECT_NE(log.find("2 file(s): 0 built, 2 up to date"), std::string::npos) << log;
  ASSERT_EQ(pmbuild("-i '" + in + "' -o '" + out + "'", &log), 0) << log;
  EXPECT_NE(log.find("2 file(s): 2 built, 0 up to date"), std::string::npos) << log;
}

// The lines of `log` that start with `prefix`, in order.
std::vector<std::string> lines_starting(const std::string& log, const std::string& prefix) {
  std::vector<std::string> out;
  std::istringstream ss(log);
  for (std::string line; std::getline(ss, line);)
    if (line.rfind(prefix, 0) == 0) out.push_back(line);
  return out;
}

// Batch mode shows what single-file pmbuild warns about, each line naming its file, a file's
// lines together (files built side by side do not interleave), and counts the files warned about.
TEST(Cli, BatchShowsEachFilesWarnings) {
  const std::string in = test::temp_path("batch_warn_in"), out = test::temp_path("batch_warn_out");
  fs::create_directories(in);
  // BCN_Epileptic: three skinned nodes with transforms of their own; odd_degenerate_faces: two
  // degenerate triangles removed; hand: no warning.
  fs::copy_file(test::test_model("BCN_Epileptic.glb"), in + "/BCN_Epileptic.glb");
  fs::copy_file(PM_SOURCE_DIR "/tests/data/odd/odd_degenerate_faces.glb", in + "/odd_degenerate_faces.glb");
  fs::copy_file(test::asset("hand.glb"), in + "/hand.glb");
  std::string single;
  ASSERT_EQ(pmbuild("-i '" + in + "/BCN_Epileptic.glb' -o '" + test::temp_path("batch_warn_single.glb") + "'", &single), 0);
  const std::vector<std::string> bcn = lines_starting(single, "pmbuild: warning: " + in + "/BCN_Epileptic.glb: ");
  ASSERT_EQ(bcn.size(), 3u) << single;

  std::string log;
  EXPECT_EQ(pmbuild("-i '" + in + "' -o '" + out + "' --threads 3", &log), 0) << log;
  EXPECT_NE(log.find("3 file(s): 3 built, 0 up to date, 0 failed, 2 with warnings"), std::string::npos) << log;
  const std::vector<std::string> warnings = lines_starting(log, "pmbuild: warning: ");
  ASSERT_EQ(warnings.size(), 4u) << log;
  const auto first = std::find(warnings.begin(), warnings.end(), bcn[0]);
  ASSERT_LE(first + 3, warnings.end()) << log;
  EXPECT_TRUE(std::equal(bcn.begin(), bcn.end(), first)) << "BCN_Epileptic's warnings are not together:\n" << log;
  EXPECT_NE(log.find("pmbuild: warning: " + in + "/odd_degenerate_faces.glb: 2 degenerate triangles"), std::string::npos) << log;
  EXPECT_EQ(log.find("hand.glb: "), std::string::npos) << log;

  EXPECT_EQ(pmbuild("-q --force -i '" + in + "' -o '" + out + "'", &log), 0) << log;
  EXPECT_EQ(log, "");
}

// The .glb files in `dir`.
std::set<std::string> glb_files(const std::string& dir) {
  std::set<std::string> glb;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".glb") glb.insert(e.path().filename().string());
  return glb;
}

// Runs `pmbuild args` with its output in `log`, sends it `signal` once `out` holds more .glb files
// than it did at the start, and returns its wait status.
int interrupted_pmbuild(std::vector<std::string> args, const std::string& out, int signal, std::string* log) {
  const std::size_t before = glb_files(out).size();
  const std::string log_path = test::temp_path("batch_int.log");
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&files, 1, 2);
  posix_spawnattr_t attr;  // the signal at its default even if this test runs with it ignored
  posix_spawnattr_init(&attr);
  sigset_t defaults, none;
  sigemptyset(&defaults);
  sigaddset(&defaults, signal);
  sigemptyset(&none);
  posix_spawnattr_setsigdefault(&attr, &defaults);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETSIGMASK);
  args.insert(args.begin(), PM_PMBUILD);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, PM_PMBUILD, &files, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  posix_spawnattr_destroy(&attr);
  if (spawned != 0 || pid <= 0) {
    ADD_FAILURE() << "cannot start pmbuild";
    return -1;
  }
  const auto limit = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (glb_files(out).size() <= before && std::chrono::steady_clock::now() < limit) usleep(1000);
  kill(pid, signal);
  int status = 0;
  waitpid(pid, &status, 0);
  std::ifstream f(log_path);
  log->assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  return status;
}

// Ctrl-C (then SIGTERM) in the middle of a batch: the files being written are finished, nothing
// else is written, no temporary file is left, the manifest records exactly the outputs there,
// pmbuild says so and ends by the signal; the next run builds the rest.
TEST(Cli, BatchInterruptedLeavesNoPartialFile) {
  const std::string in = test::temp_path("batch_int_in"), out = test::temp_path("batch_int_out");
  fs::create_directories(in);
  constexpr std::size_t kInputs = 12;
  for (std::size_t k = 0; k < kInputs; ++k) fs::copy_file(test::test_model("BCN_Epileptic.glb"), in + "/m" + std::to_string(k) + ".glb");
  std::size_t built_before = 0;
  for (int signal : {SIGINT, SIGTERM}) {
    std::string log;
    const int status = interrupted_pmbuild({"-i", in, "-o", out, "--threads", "3"}, out, signal, &log);
    const std::string name = signal == SIGINT ? "SIGINT" : "SIGTERM";
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == signal) << name << ": status " << status << "\n" << log;
    EXPECT_NE(log.find("pmbuild: interrupted by " + name + ": "), std::string::npos) << log;
    const std::set<std::string> built = glb_files(out);
    EXPECT_GT(built.size(), built_before) << log;
    EXPECT_LT(built.size(), kInputs) << "the batch ended before " << name << ": " << log;
    for (const fs::directory_entry& e : fs::directory_iterator(out))
      EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << "left behind: " << e.path();
    for (const std::string& file : built) EXPECT_TRUE(load_container(out + "/" + file)) << file << " is not whole";
    const nlohmann::json manifest = nlohmann::json::parse(std::ifstream(out + "/pmbuild-manifest.json"));
    std::set<std::string> recorded;
    for (const auto& entry : manifest.items()) recorded.insert(entry.key());
    EXPECT_EQ(recorded, built) << name;
    built_before = built.size();
  }
  std::string rest;
  EXPECT_EQ(pmbuild("-i '" + in + "' -o '" + out + "' --threads 3", &rest), 0) << rest;
  const std::string expected = std::to_string(kInputs) + " file(s): " + std::to_string(kInputs - built_before) +
                               " built, " + std::to_string(built_before) + " up to date, 0 failed";
  EXPECT_NE(rest.find(expected), std::string::npos) << rest;
}

// ---- The asset zoo (docs/quality.md, "Asset zoo") -----------------------------------------------
// Every skinned model of Debian's assimp-testmodels that `assimp export` turns into a glb (all 447
// files tried with assimp 5.2: 328 convert, these 18 have a skinned triangle mesh), plus the
// repository's own. Each: the container has no validator error its input lacks, its finest level
// is the input's triangles exactly, --ratio 0.25 is a plain glTF with no new errors. Excluded from
// the sanitizer pass by its suite name (scripts/test.sh).
const std::vector<std::string> kZooAssimp = {
    "BVH/01_01.bvh", "BVH/01_03.bvh", "BVH/Boxing_Toes.bvh", "CSM/ThomasFechten.csm",
    "Collada/cameras.dae", "Collada/lights.dae", "FBX/animation_with_skeleton.fbx", "FBX/huesitos.fbx",
    "MD5/SimpleCube.md5mesh", "SMD/WusonSMD.smd", "SMD/holy_grailref.smd", "SMD/triangle.smd",
    "X/BCN_Epileptic.X", "X/Testwuson.X", "X/test_cube_binary.x", "X/test_cube_compressed.x",
    "X/test_cube_text.x", "glTF2/simple_skin/simple_skin.gltf",
};

std::vector<std::string> zoo_models() {
  std::vector<std::string> out = {"hand.glb", "Fox.glb", "BCN_Epileptic.glb", "Testwuson.glb"};
  out.insert(out.end(), kZooAssimp.begin(), kZooAssimp.end());
  return out;
}

std::string zoo_input(const std::string& name) {
  if (name == "hand.glb") return test::asset(name);
  if (name.find('/') == std::string::npos) return test::test_model(name);
  return test::assimp_model(name);
}

// Every triangle as its three corner positions, rotated to start at the smallest, sorted; triangles
// with two equal corners (the builder removes them, with a warning) are left out.
std::vector<std::array<float, 9>> triangle_set(const Scene& scene) {
  std::vector<std::array<float, 9>> out;
  for (const Primitive& p : scene.primitives)
    for (std::size_t t = 0; t + 2 < p.indices.size(); t += 3) {
      std::array<glm::vec3, 3> c{p.positions[p.indices[t]], p.positions[p.indices[t + 1]], p.positions[p.indices[t + 2]]};
      if (c[0] == c[1] || c[1] == c[2] || c[0] == c[2]) continue;
      auto less = [](const glm::vec3& a, const glm::vec3& b) {
        return std::tie(a.x, a.y, a.z) < std::tie(b.x, b.y, b.z);
      };
      const int first = less(c[1], c[0]) ? (less(c[2], c[1]) ? 2 : 1) : (less(c[2], c[0]) ? 2 : 0);
      std::array<float, 9> key;
      for (int k = 0; k < 3; ++k)
        for (int a = 0; a < 3; ++a) key[3 * k + a] = c[(first + k) % 3][a];
      out.push_back(key);
    }
  std::sort(out.begin(), out.end());
  return out;
}

class AssetZoo : public testing::TestWithParam<std::string> {};

TEST_P(AssetZoo, BuildsValidatorCleanAndRoundTripsExactly) {
  const std::string in = zoo_input(GetParam());
  std::string stem = GetParam();
  std::replace(stem.begin(), stem.end(), '/', '_');
  const std::string pm_out = test::temp_path("zoo_" + stem + ".pm.glb"), low = test::temp_path("zoo_" + stem + ".r25.glb");
  std::string log;
  ASSERT_EQ(pmbuild("-q -i '" + in + "' -o '" + pm_out + "'", &log), 0) << log;
  expect_no_new_errors(in, pm_out);
  auto input = load_scene(in);
  ASSERT_TRUE(input) << input.error().message;
  auto container = load_container(pm_out);
  ASSERT_TRUE(container) << container.error().message;
  EXPECT_TRUE(triangle_set(container->scene) == triangle_set(*input)) << "the finest level is not the input";
  ASSERT_EQ(pmbuild("-q -i '" + in + "' -o '" + low + "' --ratio 0.25", &log), 0) << log;
  expect_no_new_errors(in, low);
  auto plain = load_scene(low);
  ASSERT_TRUE(plain) << plain.error().message;
  EXPECT_FALSE(has_container_extension(*plain));
}

INSTANTIATE_TEST_SUITE_P(Zoo, AssetZoo, testing::ValuesIn(zoo_models()), [](const testing::TestParamInfo<std::string>& info) {
  std::string name;
  for (char c : info.param) name += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return name;
});

// glTF 1.0 files (assimp-testmodels has seven) are named as such, not misread as 2.0.
TEST(Cli, Gltf1FilesSayGltf1IsNotSupported) {
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(PM_ASSIMP_MODELS "/glTF")) {
    const std::string ext = e.path().extension().string();
    if (ext != ".gltf" && ext != ".glb") continue;
    ++files;
    std::string log;
    EXPECT_EQ(pmbuild("-i '" + e.path().string() + "' -o '" + test::temp_path("gltf1.glb") + "'", &log), 1) << log;
    EXPECT_NE(log.find("glTF 1.0 is not supported"), std::string::npos) << log;
  }
  EXPECT_EQ(files, 7);
}

}  // namespace
}  // namespace pm
