// Whole-process pmbuild against Debian's gltfpack on the same files, run alternately in one
// process so that both see the same machine load; prints each one's CPU time (user + system),
// wall time and peak memory, and the ratios the speed targets are stated in:
//   build-test/bench/pm_process_bench [--runs N] [--pmbuild P] [--baseline P0] [--gltfpack G]
//                                     [--threads T] IN.glb...
// (pm_subdivide makes the characters: pm_subdivide Testwuson 2 wuson60k.glb). Medians over the
// runs; pmbuild runs with --threads 1 unless --threads says otherwise, gltfpack with -si 0.1.
// --baseline P0 also runs another pmbuild (an older build) in the same rotation.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

namespace {

struct Run {
  double cpu_s = 0, wall_s = 0, peak_mb = 0;
};

std::string g_dir;  // the outputs' folder, removed on every way out

void remove_outputs() {
  std::error_code ignored;
  if (!g_dir.empty()) std::filesystem::remove_all(g_dir, ignored);
}

[[noreturn]] void fail_and_clean(int code) {
  remove_outputs();
  std::exit(code);
}

// Runs argv to completion with stdout and stderr discarded; its rusage gives CPU and peak RSS.
Run run(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::fflush(stdout);  // or the child would write what is buffered again
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid < 0) {
    std::perror("fork");
    fail_and_clean(1);
  }
  if (pid == 0) {
    std::freopen("/dev/null", "w", stdout);
    std::freopen("/dev/null", "w", stderr);
    execvp(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  rusage usage{};
  if (wait4(pid, &status, 0, &usage) != pid) {
    std::perror("wait4");
    fail_and_clean(1);
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::fprintf(stderr, "pm_process_bench: %s failed (status %d)\n", args[0].c_str(), status);
    fail_and_clean(1);
  }
  Run r;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.cpu_s = double(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) + 1e-6 * double(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
  r.peak_mb = double(usage.ru_maxrss) / 1024.0;  // KB on Linux
  return r;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Summary {
  double cpu, wall, peak;
};

Summary summarise(const std::vector<Run>& runs) {
  std::vector<double> cpu, wall, peak;
  for (const Run& r : runs) {
    cpu.push_back(r.cpu_s);
    wall.push_back(r.wall_s);
    peak.push_back(r.peak_mb);
  }
  return {median(cpu), median(wall), median(peak)};
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 5;
  std::string pmbuild = PM_PMBUILD, gltfpack = "gltfpack", threads = "1", baseline;
  std::vector<std::string> inputs;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "pm_process_bench: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--runs") runs = std::max(1, std::atoi(value().c_str()));
    else if (a == "--pmbuild") pmbuild = value();
    else if (a == "--gltfpack") gltfpack = value();
    else if (a == "--baseline") baseline = value();
    else if (a == "--threads") threads = value();
    else if (a.rfind("--", 0) == 0) {
      std::fprintf(stderr, "usage: %s [--runs N] [--pmbuild P] [--baseline P0] [--gltfpack G] [--threads T] IN.glb...\n", argv[0]);
      return 2;
    } else inputs.push_back(a);
  }
  if (inputs.empty()) {
    std::fprintf(stderr, "usage: %s [--runs N] [--pmbuild P] [--baseline P0] [--gltfpack G] [--threads T] IN.glb...\n", argv[0]);
    return 2;
  }
  char dir[] = "/tmp/pm_process_bench.XXXXXX";
  if (!mkdtemp(dir)) {
    std::perror("mkdtemp");
    return 1;
  }
  g_dir = dir;
  const std::string out_pm = std::string(dir) + "/pm.glb", out_gp = std::string(dir) + "/gltfpack.glb";
  std::printf("%-28s %-9s %9s %9s %9s   (medians of %d alternating runs)\n", "input", "tool", "CPU s", "wall s", "peak MB", runs);
  for (const std::string& in : inputs) {
    std::vector<Run> pm, gp, base;
    for (int r = 0; r < runs; ++r) {
      pm.push_back(run({pmbuild, "-i", in, "-o", out_pm, "-q", "--threads", threads}));
      gp.push_back(run({gltfpack, "-si", "0.1", "-i", in, "-o", out_gp}));
      if (!baseline.empty()) base.push_back(run({baseline, "-i", in, "-o", out_pm, "-q", "--threads", threads}));
    }
    const Summary a = summarise(pm), b = summarise(gp);
    auto ratio = [](const char* what, const Summary& x, const Summary& y) {
      std::printf("%-28s %-9s %8.2fx %8.2fx %8.2fx\n", "", what, x.cpu / std::max(y.cpu, 1e-3), x.wall / std::max(y.wall, 1e-3),
                  x.peak / std::max(y.peak, 1e-3));
    };
    const std::string name = in.substr(in.find_last_of('/') + 1);
    std::printf("%-28s %-9s %9.3f %9.3f %9.1f\n", name.c_str(), "pmbuild", a.cpu, a.wall, a.peak);
    std::printf("%-28s %-9s %9.3f %9.3f %9.1f\n", "", "gltfpack", b.cpu, b.wall, b.peak);
    ratio("/gltfpack", a, b);
    if (!baseline.empty()) {
      const Summary c = summarise(base);
      std::printf("%-28s %-9s %9.3f %9.3f %9.1f\n", "", "baseline", c.cpu, c.wall, c.peak);
      ratio("/baseline", a, c);
    }
    std::fflush(stdout);
  }
  remove_outputs();
  return 0;
}
