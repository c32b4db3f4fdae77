// pmview streaming (issue 18 item 3): --stream BYTES_PER_S headless on a streamable container,
// the same from a URL served by python3 -m http.server on loopback, and a server that sends a
// part of the file and then nothing (--stream-timeout).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "pm/container.h"
#include "pm/gltf_import.h"
#include "pm/stream_reader.h"

namespace {

std::string tmp(const std::string& name) {
  std::filesystem::create_directories(PM_TEST_TMP);
  return std::string(PM_TEST_TMP) + "/" + name;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// `input` built streamable into tmp(`name`) (pmbuild writes it whole or not at all).
std::string streamable(const std::string& input, const std::string& name) {
  const std::string out = tmp(name);
  const std::string cmd = std::string(PMBUILD) + " -q -i " + input + " -o " + out + " --streamable > /dev/null";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("pmbuild failed: " + cmd);
  return out;
}

// The hand: a skin, three clips, one PM domain; its head (JSON, skin, clips) is a few percent of the file.
const std::string& hand() {
  static const std::string path = streamable(std::string(PM_SOURCE_DIR) + "/assets/hand.glb", "stream_hand.glb");
  return path;
}

// Fox: a texture (after the stream) and a long clip (in the head, before the stream).
const std::string& fox() {
  static const std::string path = streamable(std::string(PM_TEST_MODELS) + "/Fox.glb", "stream_fox.glb");
  return path;
}

// pmview with `args`, stdout + stderr into *out; its exit status, and the seconds it took. `timeout`
// (coreutils) bounds it: a hang fails the test instead of stalling ctest.
int pmview(const std::string& args, std::string* out, double* seconds = nullptr, int limit_s = 120) {
  const std::string file = tmp("stream_out_" + std::to_string(::getpid()) + ".txt");
  const auto t0 = std::chrono::steady_clock::now();
  const int status = std::system(("timeout " + std::to_string(limit_s) + " " + PMVIEW + " " + args + " > " + file + " 2>&1").c_str());
  if (seconds) *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  *out = slurp(file);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

struct Row {
  double time, distance_world, level, triangles, bytes;
};

std::vector<Row> read_capture(const std::string& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "frame,time,distance_radii,distance_world,level,triangles,vsplits,lod_ms,draw_ms,draw_wall_ms,morphing,bytes");
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string f;
    std::vector<double> v;
    while (std::getline(ss, f, ',')) v.push_back(std::stod(f));
    EXPECT_EQ(v.size(), 12u) << line;
    if (v.size() == 12) rows.push_back({v[1], v[3], v[4], v[5], v[11]});
  }
  return rows;
}

// Triangles a full load draws at the finest level (the reference for the stream's last frame).
double full_triangles(const std::string& file) {
  const std::string csv = tmp("stream_full_" + std::to_string(::getpid()) + ".csv");
  std::string out;
  EXPECT_EQ(pmview("--headless --size 160x120 --frames 1 --lod full --clip none --capture " + csv + " " + file, &out), 0) << out;
  const std::vector<Row> rows = read_capture(csv);
  return rows.empty() ? -1 : rows.back().triangles;
}

// The bytes the first drawable level needs, as the layout places them: every domain's base mesh
// and the head scene without its clips (the JSON and every view pm::load_scene_head reads then;
// the viewer draws the rest pose until the clips' keys arrived).
double first_level_bytes(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  pm::StreamReader reader;
  reader.feed(bytes.data(), bytes.size());
  EXPECT_FALSE(reader.failed()) << reader.error();
  nlohmann::json doc = nlohmann::json::parse(reader.json());
  doc.erase("animations");
  doc["extensions"][pm::kExtensionName].erase("poses");
  auto head = pm::scene_head_size(doc.dump());
  EXPECT_TRUE(head) << head.error().message;
  return double(std::max<uint64_t>(reader.bin_begin() + (head ? *head : 0), reader.bases_end()));
}

// What a stream's capture must show: bytes and level never fall, the first drawn frame as soon as
// the first level's bytes are in (`least` of them, and at most `frame_bytes` more: the frame that
// took them), the last one the full model. Returns the first drawn frame's bytes.
double expect_stream_capture(const std::vector<Row>& rows, double size, double full, double least, double frame_bytes) {
  EXPECT_FALSE(rows.empty());
  if (rows.empty()) return -1;
  double first = -1;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (i) {
      EXPECT_GE(rows[i].bytes, rows[i - 1].bytes) << "frame " << i;
      EXPECT_GE(rows[i].level, rows[i - 1].level) << "frame " << i;
    }
    if (first < 0 && rows[i].triangles > 0) first = rows[i].bytes;
  }
  EXPECT_GE(first, least) << "first drawn frame after " << first << " of " << size << " bytes";
  EXPECT_LE(first, least + frame_bytes + 1) << "first drawn frame after " << first << " of " << size << " bytes";
  EXPECT_EQ(rows.back().bytes, size);
  EXPECT_EQ(rows.back().triangles, full);
  return first;
}

// --stream at 100 kB/s (30 frames per second of stream time): the first frame as soon as the head
// and the base mesh are in, then refinement, the last frame the full load's.
TEST(ViewerStream, HeadlessFileAtARate) {
  const std::string& file = hand();
  const double size = double(std::filesystem::file_size(file)), full = full_triangles(file);
  const std::string csv = tmp("stream_rate.csv");
  std::string out;
  ASSERT_EQ(pmview("--headless --size 160x120 --lod full --clip none --stream 100000 --capture " + csv + " " + file, &out), 0) << out;
  const std::vector<Row> rows = read_capture(csv);
  const double least = first_level_bytes(file);
  const double first = expect_stream_capture(rows, size, full, least, 100000.0 / 30.0);
  // The issue's target, 5% of the file: the hand's JSON, skin and base mesh are 2.9% of it.
  EXPECT_LT(first, 0.05 * size);
  // Many levels in between (the stream refines, not one jump from nothing to everything).
  std::size_t levels = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) levels += rows[i].level != rows[i - 1].level;
  EXPECT_GE(levels, 10u);
  std::printf("hand streamable: %.0f bytes, first level complete at %.0f, first frame after %.0f bytes (%.2f%%), %zu frames, %zu level "
              "changes\n%s",
              size, least, first, 100.0 * first / size, rows.size(), levels, out.c_str());
  EXPECT_NE(out.find("pmview: stream: first frame at"), std::string::npos) << out;
}

// Fox: its base mesh comes first (drawn in the rest pose), then its long clip's keys (over half of
// the file) before the splits, its texture last; the last frame, the whole file opened, is the
// full load's, textured.
TEST(ViewerStream, HeadlessTexturedModel) {
  const std::string& file = fox();
  const double size = double(std::filesystem::file_size(file)), full = full_triangles(file);
  const std::string csv = tmp("stream_fox.csv");
  std::string out;
  ASSERT_EQ(pmview("--headless --size 160x120 --lod full --stream 200000 --capture " + csv + " " + file, &out), 0) << out;
  const std::vector<Row> rows = read_capture(csv);
  const double first = expect_stream_capture(rows, size, full, first_level_bytes(file), 200000.0 / 30.0);
  // The rest pose until the clip's keys are in, then the splits: several levels before the end.
  std::size_t levels = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) levels += rows[i].level != rows[i - 1].level;
  EXPECT_GE(levels, 3u);
  std::printf("Fox streamable: %.0f bytes, first frame after %.0f bytes (%.2f%%), %zu level changes\n%s", size, first,
              100.0 * first / size, levels, out.c_str());
}

// The camera frames the model as it grows: Fox's first level (4 of its 576 triangles) is a
// fraction of its size, and the stream ends framed as the whole file opened is (the camera at the
// same distance, --distance being in radii of the framing sphere), in the rest pose and over its clip.
TEST(ViewerStream, FramingFollowsTheModelToTheWholeFilesFraming) {
  const std::string& file = fox();
  for (const std::string clip : {"--clip none", ""}) {
    SCOPED_TRACE(clip.empty() ? "its clip" : clip);
    const std::string whole_csv = tmp("stream_frame_whole.csv"), stream_csv = tmp("stream_frame_stream.csv");
    std::string out;
    ASSERT_EQ(pmview("--headless --size 160x120 --frames 1 " + clip + " --capture " + whole_csv + " " + file, &out), 0) << out;
    ASSERT_EQ(pmview("--headless --size 160x120 --stream 200000 " + clip + " --capture " + stream_csv + " " + file, &out), 0) << out;
    const std::vector<Row> whole = read_capture(whole_csv), rows = read_capture(stream_csv);
    ASSERT_FALSE(whole.empty());
    ASSERT_FALSE(rows.empty());
    const double framed = whole[0].distance_world;
    ASSERT_GT(framed, 0.0);
    EXPECT_NEAR(rows.back().distance_world, framed, 1e-4 * framed);
    // Drawn frames before the end: never framed on a model that is not the one drawn (the first
    // level's sphere is far smaller), and once refined, within 5% of the whole file's framing.
    double first = -1;
    for (const Row& r : rows)
      if (r.triangles > 0 && first < 0) first = r.distance_world;
    EXPECT_GT(first, 0.0);
    EXPECT_LT(first, 0.9 * framed) << "the first level is framed as it is, not at the full model's size";
    std::printf("Fox framing %s: whole file %.4f, first drawn frame %.4f, last %.4f (distance_world)\n",
                clip.c_str(), framed, first, rows.back().distance_world);
  }
}

// A loopback port nothing listens on now.
int free_port() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t n = sizeof a;
  if (::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &n) != 0) {
    ::close(s);
    return -1;
  }
  ::close(s);
  return ntohs(a.sin_port);
}

bool accepts(int port) {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(uint16_t(port));
  const bool ok = ::connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(s);
  return ok;
}

// A server process the test started (by its pid), stopped when it goes out of scope.
class Server {
 public:
  explicit Server(std::vector<std::string> argv, const std::string& log) {
    pid_ = ::fork();
    if (pid_ == 0) {
      std::freopen(log.c_str(), "w", stdout);
      std::freopen(log.c_str(), "a", stderr);
      std::vector<char*> args;
      for (std::string& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      ::execvp(args[0], args.data());
      std::_Exit(127);
    }
  }
  ~Server() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  bool wait_listening(int port) const {
    for (int i = 0; i < 200; ++i) {
      if (accepts(port)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

 private:
  pid_t pid_ = -1;
};

// python3 -m http.server serving `dir` on a free loopback port (log in tmp(`log`)), and its base URL.
struct FileServer {
  std::unique_ptr<Server> server;
  std::string base;  // "http://127.0.0.1:PORT/"
};
FileServer serve(const std::string& dir, const std::string& log) {
  const int port = free_port();
  if (port <= 0) return {};
  auto server = std::make_unique<Server>(
      std::vector<std::string>{"python3", "-m", "http.server", std::to_string(port), "--bind", "127.0.0.1", "--directory", dir}, tmp(log));
  if (!server->wait_listening(port)) return {};
  return {std::move(server), "http://127.0.0.1:" + std::to_string(port) + "/"};
}

// The file from python3 -m http.server on loopback: read as it arrives; with --stream the rate is
// capped. Both end at the full model; the capped one draws its first frame early.
TEST(ViewerStream, HeadlessFromHttp) {
  const std::string& file = hand();
  const double size = double(std::filesystem::file_size(file)), full = full_triangles(file);
  const std::string dir = tmp("http_root");
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(file, dir + "/x.pm.glb", std::filesystem::copy_options::overwrite_existing);
  const FileServer server = serve(dir, "http_server.log");
  ASSERT_TRUE(server.server) << slurp(tmp("http_server.log"));
  const std::string url = server.base + "x.pm.glb";
  {  // as fast as it comes
    const std::string csv = tmp("stream_http.csv");
    std::string out;
    ASSERT_EQ(pmview("--headless --size 160x120 --lod full --clip none --capture " + csv + " " + url, &out), 0) << out;
    const std::vector<Row> rows = read_capture(csv);
    ASSERT_FALSE(rows.empty());
    EXPECT_EQ(rows.back().bytes, size);
    EXPECT_EQ(rows.back().triangles, full);
    for (std::size_t i = 1; i < rows.size(); ++i) EXPECT_GE(rows[i].level, rows[i - 1].level);
  }
  {  // capped at 200 kB/s: by the wall clock, so a few seconds
    const std::string csv = tmp("stream_http_rate.csv");
    std::string out;
    double seconds = 0;
    ASSERT_EQ(pmview("--headless --size 160x120 --lod full --clip none --stream 200000 --capture " + csv + " " + url, &out, &seconds), 0)
        << out;
    // HTTP frames keep pace with the wall clock; the cap hands out by stream time, so a frame
    // late on the clock may take two frames' bytes at once.
    const double first = expect_stream_capture(read_capture(csv), size, full, first_level_bytes(file), 2 * 200000.0 / 30.0);
    std::printf("HTTP at 200 kB/s: %.1f s, first frame after %.0f bytes\n%s", seconds, first, out.c_str());
    EXPECT_GT(seconds, 0.8 * size / 200000.0);
  }
  {  // a file that is not there: the HTTP error, exit 1, no hang
    std::string out;
    EXPECT_EQ(pmview("--headless --size 160x120 " + server.base + "missing.glb", &out), 1) << out;
    EXPECT_NE(out.find("404"), std::string::npos) << out;
  }
}

// A server that sends the headers and the first N bytes, then nothing, forever.
const char* kTrickle = R"(import socket, sys, threading, time
data = open(sys.argv[1], 'rb').read()
n = int(sys.argv[2])
s = socket.socket()
s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
s.bind(('127.0.0.1', int(sys.argv[3])))
s.listen(4)
def serve(c):
    try:
        req = b''
        while b'\r\n\r\n' not in req:
            chunk = c.recv(4096)
            if not chunk:
                return  # a probe that only connected
            req += chunk
        c.sendall(b'HTTP/1.1 200 OK\r\nContent-Type: model/gltf-binary\r\nContent-Length: %d\r\n\r\n' % len(data))
        c.sendall(data[:n])
        time.sleep(3600)
    except OSError:
        pass
while True:
    c, _ = s.accept()
    threading.Thread(target=serve, args=(c,), daemon=True).start()
)";

// With --stream-timeout 2 pmview ends soon after the bytes stopped, having drawn a level, and

// --list-clips with a URL: a streamable container's clips come from its head, so the listing
// needs a fraction of the file (the hand's at 100 kB/s: well under half the time the whole file
// takes); a plain glTF's come with the whole file. Each lists what the file itself lists.
TEST(ViewerStream, ListClipsOfAUrl) {
  const std::string dir = tmp("http_clips");
  std::filesystem::create_directories(dir);
  const std::string plain = std::string(PM_TEST_MODELS) + "/Fox.glb";
  std::filesystem::copy_file(hand(), dir + "/hand.pm.glb", std::filesystem::copy_options::overwrite_existing);
  std::filesystem::copy_file(plain, dir + "/fox.glb", std::filesystem::copy_options::overwrite_existing);
  const FileServer server = serve(dir, "http_clips_server.log");
  ASSERT_TRUE(server.server) << slurp(tmp("http_clips_server.log"));
  const std::string& base = server.base;
  for (const auto& [file, name, rate] : {std::tuple{hand(), "hand.pm.glb", 100000.0}, std::tuple{plain, "fox.glb", 0.0}}) {
    SCOPED_TRACE(name);
    std::string local, remote;
    ASSERT_EQ(pmview("--list-clips " + file, &local), 0) << local;
    double seconds = 0;
    const std::string cap = rate > 0 ? "--stream " + std::to_string(int(rate)) + " " : "";
    ASSERT_EQ(pmview("--list-clips " + cap + base + name, &remote, &seconds), 0) << remote;
    EXPECT_EQ(remote, local);
    EXPECT_NE(local.find("\t"), std::string::npos) << local;  // at least one clip listed
    if (rate > 0) {
      const double whole = double(std::filesystem::file_size(file)) / rate;
      EXPECT_LT(seconds, 0.5 * whole) << "listed in " << seconds << " s; the whole file takes " << whole << " s";
      std::printf("--list-clips of the hand's URL at %.0f B/s: %.2f s (the whole file: %.2f s)\n", rate, seconds, whole);
    }
  }
  std::string out;
  EXPECT_EQ(pmview("--list-clips " + base + "missing.glb", &out), 1) << out;
  EXPECT_NE(out.find("404"), std::string::npos) << out;
}
// says the stream stopped; the level it drew is kept (exit 0: something drawable arrived).
TEST(ViewerStream, StalledServerTimesOutWithTheLastLevel) {
  const std::string& file = hand();
  const double size = double(std::filesystem::file_size(file));
  // Where the first level is complete (the file at a rate says), then a quarter of the rest.
  std::string out;
  const std::string csv0 = tmp("stream_probe.csv");
  ASSERT_EQ(pmview("--headless --size 160x120 --clip none --stream 100000 --capture " + csv0 + " " + file, &out), 0) << out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, std::regex("after (\\d+) bytes"))) << out;
  const double first = std::stod(m[1]);
  const long n = long(first + (size - first) / 4);
  const std::string script = tmp("trickle.py");
  std::ofstream(script) << kTrickle;
  const int port = free_port();
  ASSERT_GT(port, 0);
  Server server({"python3", script, file, std::to_string(n), std::to_string(port)}, tmp("trickle.log"));
  ASSERT_TRUE(server.wait_listening(port)) << slurp(tmp("trickle.log"));
  const std::string csv = tmp("stream_stall.csv");
  double seconds = 0;
  const int rc = pmview("--headless --size 160x120 --clip none --lod full --stream-timeout 2 --capture " + csv + " http://127.0.0.1:" +
                            std::to_string(port) + "/x.pm.glb",
                        &out, &seconds, 60);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_LT(seconds, 10.0) << out;  // 2 s after the last byte, plus the start
  EXPECT_NE(out.find("the stream stopped: no byte for 2 s"), std::string::npos) << out;
  const std::vector<Row> rows = read_capture(csv);
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows.back().bytes, double(n));
  EXPECT_GT(rows.back().triangles, 0);
  EXPECT_GT(rows.back().level, 0);
  std::printf("stalled after %ld of %.0f bytes: ended in %.1f s at level %.0f, %.0f triangles\n%s", n, size, seconds, rows.back().level,
              rows.back().triangles, out.c_str());
}

// A stream cut short (a file truncated at 60%): the reader's error printed, the last level drawn,
// exit 0; cut before anything drawable: exit 1 with the error.
TEST(ViewerStream, TruncatedFileKeepsTheLastLevel) {
  const std::string& file = hand();
  const auto size = std::filesystem::file_size(file);
  std::ifstream in(file, std::ios::binary);
  std::vector<char> bytes(size);
  in.read(bytes.data(), std::streamsize(size));
  for (const auto& [fraction, drawable] : {std::pair{0.6, true}, std::pair{0.002, false}}) {
    const std::string cut = tmp("stream_cut_" + std::to_string(int(fraction * 1000)) + ".glb");
    std::ofstream(cut, std::ios::binary).write(bytes.data(), std::streamsize(double(size) * fraction));
    std::string out;
    const std::string csv = tmp("stream_cut.csv");
    const int rc = pmview("--headless --size 160x120 --clip none --stream 1000000 --capture " + csv + " " + cut, &out);
    EXPECT_EQ(rc, drawable ? 0 : 1) << out;
    EXPECT_NE(out.find("pmview: stream: "), std::string::npos) << out;
    if (drawable) {
      const std::vector<Row> rows = read_capture(csv);
      ASSERT_FALSE(rows.empty());
      EXPECT_GT(rows.back().triangles, 0);
      EXPECT_NE(out.find("the last level stays"), std::string::npos) << out;
    }
  }
}

// Options: --stream needs a rate; a file that is not streamable shows once whole.
TEST(ViewerStream, OptionsAndAPlainFile) {
  std::string out;
  EXPECT_EQ(pmview("--headless --stream 0 " + hand(), &out), 1);
  EXPECT_NE(out.find("--stream needs bytes per second"), std::string::npos) << out;
  EXPECT_EQ(pmview("--headless --stream-timeout -1 " + hand(), &out), 1);
  const std::string plain = std::string(PM_SOURCE_DIR) + "/assets/hand.glb";
  const std::string csv = tmp("stream_plain.csv");
  ASSERT_EQ(pmview("--headless --size 160x120 --clip none --stream 1000000 --capture " + csv + " " + plain, &out), 0) << out;
  EXPECT_NE(out.find("not a streamable container"), std::string::npos) << out;
  const std::vector<Row> rows = read_capture(csv);
  ASSERT_FALSE(rows.empty());
  // Nothing drawn before the whole file arrived.
  for (const Row& r : rows) {
    if (r.triangles > 0) {
      EXPECT_EQ(r.bytes, double(std::filesystem::file_size(plain)));
    }
  }
  EXPECT_GT(rows.back().triangles, 0);
}

}  // namespace
