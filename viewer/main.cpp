// pmview FILE: the window (GLFW + Dear ImGui inspector) or --headless (OSMesa).
#include <algorithm>
#include <cstdio>
#include <exception>
#include <memory>

#include "app.h"

namespace pmview {
int run_window(const Options& o);  // window.cpp
}

namespace {

int run(int argc, char** argv) {
  pmview::Options o;
  bool help = false;
  std::string error;
  if (!pmview::parse_options(argc, argv, &o, &help, &error)) {
    std::fprintf(stderr, "pmview: %s (pmview --help lists the options)\n", error.c_str());
    return 1;
  }
  if (help) {
    std::printf("%s", pmview::usage().c_str());
    return 0;
  }
  if (o.list_clips) {
    pm::Scene scene;
    if (!pmview::read_clips(o, &scene, &error)) {
      std::fprintf(stderr, "pmview: %s\n", error.c_str());
      return 1;
    }
    for (std::size_t i = 0; i < scene.clips.size(); ++i) {
      const pm::Clip& c = scene.clips[i];
      std::printf("%zu\t%s\t%.3f s\n", i, c.name.c_str(), double(c.end - c.start));
    }
    if (scene.clips.empty()) std::printf("pmview: %s has no clips\n", o.file.c_str());
    return 0;
  }
  if (!o.headless) return pmview::run_window(o);
  std::vector<pmview::FrameStats> stats;
  pmview::HeadlessSummary sum;
  const bool ok = pmview::run_headless(o, &stats, &error, &sum);
  if (sum.streamed) {
    // What the stream gave: the first frame's time and bytes, and where it ended.
    if (!sum.note.empty()) std::fprintf(stderr, "pmview: note: %s\n", sum.note.c_str());
    if (sum.first_time >= 0)
      std::printf("pmview: stream: first frame at %.3f s after %llu bytes (%.2f%% of %llu); level %zu of %zu at the end, "
                  "%llu bytes received\n",
                  sum.first_time, static_cast<unsigned long long>(sum.first_bytes),
                  sum.total ? 100.0 * double(sum.first_bytes) / double(sum.total) : 0.0,
                  static_cast<unsigned long long>(sum.total), sum.level, sum.max_level,
                  static_cast<unsigned long long>(sum.bytes));
    if (ok && !sum.message.empty()) std::fprintf(stderr, "pmview: stream: %s (the last level stays)\n", sum.message.c_str());
    std::fflush(stdout);
  }
  if (!ok) {
    std::fprintf(stderr, "pmview: %s\n", error.c_str());
    return 1;
  }
  // Frame 0 compiles shaders and uploads buffers: medians over the frames after it (all frames when
  // there is only one).
  const std::size_t first = stats.size() > 1 ? 1 : 0;
  auto median = [&](double pmview::FrameStats::*field) {
    std::vector<double> v;
    for (std::size_t i = first; i < stats.size(); ++i) v.push_back(stats[i].*field);
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  double tris = 0;
  for (auto& s : stats) tris += double(s.triangles);
  std::printf("pmview: %zu frames %dx%d, mean %.0f triangles; median over frames %zu-%zu: draw %.3f ms (timer query) "
              "%.3f ms (wall), LOD update %.4f ms; frame 0 (warm-up) %.3f ms wall\n",
              stats.size(), o.width, o.height, tris / double(stats.size()), first, stats.size() - 1,
              median(&pmview::FrameStats::draw_ms), median(&pmview::FrameStats::draw_wall_ms),
              median(&pmview::FrameStats::lod_ms), stats[0].draw_wall_ms);
  if (o.instances > 1)
    std::printf("pmview: %d instances; per instance %zu bytes CPU (LOD state, pose) + %zu bytes GPU (index buffer); "
                "%zu bytes GPU shared (vertex buffers)\n",
                o.instances, sum.instance_cpu_bytes, sum.instance_gpu_bytes, sum.shared_gpu_bytes);
  return 0;
}

}  // namespace

// No exception leaves main(): whatever escapes is an error (exit 1), never an abort.
int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pmview: %s\n", e.what());
  } catch (...) {
    std::fprintf(stderr, "pmview: unexpected error\n");
  }
  return 1;
}
