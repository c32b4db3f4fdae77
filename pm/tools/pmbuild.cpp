// pmbuild: skinned glTF in, multi-pose progressive mesh (or one fixed level) out.
#include <signal.h>
#include <unistd.h>

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <functional>
#include <map>
#include <optional>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "pm/build.h"
#include "pm/container.h"
#include "pm/gltf_import.h"
#include "pm/split_order.h"
#include "batch.h"
#include "build_file.h"

namespace {

using pmbuild::Settings;
using pmbuild::build_file;

// Ctrl-C (SIGINT), SIGTERM and SIGHUP keep their default action (exit by the signal) while
// loading and building: nothing has been written then. Around the final writes they are held, so
// an interrupt there either comes before any file is created (nothing is written) or after the
// atomic rename (the output is complete); either way no partial or temporary file is left.
// Single-file mode only, where the builder's threads have ended before the writes; batch mode
// holds them in every thread (batch.cpp).
class HoldSignals {
 public:
  HoldSignals() {
    sigemptyset(&held_);
    for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&held_, s);
    sigprocmask(SIG_BLOCK, &held_, &old_);
  }
  ~HoldSignals() { sigprocmask(SIG_SETMASK, &old_, nullptr); }  // a pending signal lands here
  // True when one of them arrived since construction.
  bool interrupted() const {
    sigset_t pending;
    sigpending(&pending);
    for (int s : {SIGINT, SIGTERM, SIGHUP})
      if (sigismember(&pending, s)) return true;
    return false;
  }

 private:
  sigset_t held_, old_;
};

int run(int argc, char** argv) {
  CLI::App app{"pmbuild: multi-pose progressive meshes for skinned glTF 2.0 models"};
  app.set_help_flag("-h,--help", "Print this help and exit");
  std::string input, output, report;
  pmbuild::Options o;  // what shapes an output, as given
  bool quiet = false;
  std::vector<std::string> inputs, lists;
  bool force = false;
  app.add_option("-i,--input", inputs, "Input .glb/.gltf (skinned or static); several, or a folder, build each into the output folder");
  app.add_option("--list", lists, "A file naming one input per line (batch mode)");
  app.add_option("-o,--output", output, "Output .glb (progressive mesh container) or .gltf; in batch mode a folder")->required();
  app.add_flag("--force", force, "Batch mode: rebuild outputs that are up to date");
  app.add_option("--frames", o.frames, "Training frames per animation clip")->capture_default_str()->check(CLI::Range(0, 10000));
  app.add_option("--extremes", o.extremes, "Extreme joint poses: all (6 poses, every joint at once), per-joint (6 per joint), none")->capture_default_str()->check(CLI::IsMember({"all", "per-joint", "none"}));
  app.add_option("--extreme-deg", o.extreme_deg, "Rotation of the extreme poses, degrees")->capture_default_str()->check(CLI::Range(0.0f, 180.0f));
  app.add_option("--max-poses", o.max_poses, "Cap on the number of training poses (frames thinned, spread over the clips; then extremes), 0 = none")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_flag("--no-bind", o.no_bind, "Leave the bind pose out of the training poses");
  app.add_flag("--bind-only", o.bind_only, "Train on the bind pose alone (the single-pose setting of Houle and Poulin)");
  app.add_option("--placement", o.placement, "New vertex position: joint (one optimum over all poses) or paper (best single pose, Eq. 1)")->capture_default_str()->check(CLI::IsMember({"joint", "paper"}));
  app.add_option("--combine", o.combine, "Cost across poses: sum or max")->capture_default_str()->check(CLI::IsMember({"sum", "max"}));
  app.add_option("--weights", o.weights, "Weight interpolation t: optimal (chosen with the position), barycentric (corrected Eq. 2) or printed (Eq. 2 as printed)")->capture_default_str()->check(CLI::IsMember({"optimal", "barycentric", "printed"}));
  app.add_option("--lods", o.lods, "Also write discrete MSFT_lod levels at these fractions, e.g. 0.5,0.25,0.1");
  app.add_flag("--streamable", o.streamable, "Write the streamable layout (format 3.0): a viewer draws from the first bytes (the base meshes) and refines as the rest arrives");
  auto* ratio_opt = app.add_option("--ratio", o.ratio, "Write a plain skinned glTF at this fraction of the triangles instead (one budget over every domain)")->check(CLI::Range(0.0, 1.0));
  app.add_option("--target-tris", o.target_tris, "Write a plain skinned glTF with about N triangles instead")->check(CLI::NonNegativeNumber)->excludes(ratio_opt);
  app.add_option("--report", report, "Write triangles and error per level as JSON");
  app.add_option("--memory-budget", o.budget_mb, "Memory budget, MB: the input file, its external files, every array the file's counts size and the build's estimated peak (56 B per vertex and training pose, 700 B per vertex and face) must fit, or pmbuild refuses before allocating")->capture_default_str()->check(CLI::Range(std::size_t(1), std::size_t(1) << 24));
  app.add_option("--threads", o.threads, "Threads for the build, 0 = every core (the output is the same for any count)")->capture_default_str()->check(CLI::Range(0, 1024));
  app.add_flag("-q,--quiet", quiet, "Print nothing but errors");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << "pmbuild: " << e.what() << " (pmbuild -h lists the options)\n";
    return 1;
  }

  Settings settings;
  if (std::string error; !pmbuild::settings_of(o, &settings, &error)) {
    std::cerr << "pmbuild: " << error << "\n";
    return 1;
  }
  if (inputs.empty() && lists.empty()) {
    std::cerr << "pmbuild: --input is required (pmbuild -h lists the options)\n";
    return 1;
  }
  std::error_code dir_error;
  const bool batch = inputs.size() != 1 || !lists.empty() || std::filesystem::is_directory(inputs[0], dir_error);
  if (!batch) input = inputs[0];
  const bool tty = !batch && !quiet && isatty(fileno(stderr));
  if (tty)
    settings.build.progress = [](std::size_t done, std::size_t most) {
      std::fprintf(stderr, "\rpmbuild: %zu collapses (of at most %zu)", done, most);
    };
  settings.quiet = quiet;
  settings.tty = tty;
  if (!batch) {
    // Signals are held from the first write on; one that came in lands when `hold` ends.
    std::optional<HoldSignals> hold;
    return build_file(settings, input, output, report, std::cerr, [&hold] {
      hold.emplace();
      return !hold->interrupted();
    });
  }

  if (!report.empty()) {
    std::cerr << "pmbuild: --report takes a single input\n";
    return 1;
  }
  std::vector<pmbuild::BatchJob> jobs;
  std::string error;
  std::vector<std::string> skipped;  // folder entries not built (not regular files, symlinks leading out)
  const bool listed = pmbuild::batch_jobs(inputs, lists, output, &jobs, &error, &skipped);
  if (!quiet)
    for (const std::string& line : skipped) std::cerr << line << "\n";
  if (!listed) {
    std::cerr << "pmbuild: " << error << "\n";
    return 1;
  }
  // Files side by side, one thread each (a build's threads would only contend with the others').
  pmbuild::BatchOptions bo;
  bo.parallel = o.threads > 0 ? o.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  bo.quiet = quiet;
  bo.force = force;
  bo.signature = pmbuild::batch_signature(o);
  bo.builder = pmbuild::builder_text(pmbuild::executable_digest());
  settings.file_line = false;
  settings.build.threads = 1;
  return pmbuild::run_batch(jobs, output, bo, [&](const pmbuild::BatchJob& job, std::ostream& err,
                                                  const std::function<bool()>& may_write) {
    return build_file(settings, job.input, job.output, "", err, may_write);
  });
}

}  // namespace

// No exception leaves main(): whatever escapes is reported as an error (exit 1), never an abort.
int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::bad_alloc&) {
    std::cerr << "pmbuild: out of memory\n";
  } catch (const std::exception& e) {
    std::cerr << "pmbuild: " << e.what() << "\n";
  } catch (...) {
    std::cerr << "pmbuild: unexpected error\n";
  }
  return 1;
}
