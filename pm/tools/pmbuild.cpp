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

namespace {

std::vector<float> parse_fractions(const std::string& text) {
  std::vector<float> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::size_t used = 0;
    float f = std::stof(item, &used);
    if (used != item.size() || !(f > 0.0f && f < 1.0f)) throw std::invalid_argument(item);
    out.push_back(f);
  }
  return out;
}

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

// "mesh 0", "meshes 0, 3": the glTF meshes a domain simplifies.
std::string meshes_of(const pm::ProgressiveMesh& d) {
  std::vector<int> meshes;
  for (const pm::PmPrimitive& p : d.primitives)
    if (std::find(meshes.begin(), meshes.end(), p.mesh) == meshes.end()) meshes.push_back(p.mesh);
  std::string out = meshes.size() == 1 ? "mesh " : "meshes ";
  for (std::size_t k = 0; k < meshes.size(); ++k) out += (k ? ", " : "") + std::to_string(meshes[k]);
  return out;
}

// Everything the output does not keep, one line per kind: the importer's notes, attributes not
// carried, meshes passed through, degenerate triangles removed.
std::vector<std::string> loss_warnings(const pm::Scene& scene, const pm::BuildResult& result) {
  std::vector<std::string> out = scene.warnings;
  std::map<std::string, std::string> dropped;  // attribute -> where
  for (const pm::Primitive& p : scene.primitives)
    for (const std::string& name : p.dropped) {
      std::string& where = dropped[name];
      where += (where.empty() ? "" : ", ") + ("mesh " + std::to_string(p.mesh) + " primitive " + std::to_string(p.index));
    }
  for (const auto& [name, where] : dropped) out.push_back(name + " not carried into the output: " + where);
  out.insert(out.end(), result.warnings.begin(), result.warnings.end());
  std::size_t degenerate = 0;
  std::string where;
  for (std::size_t d = 0; d < result.domains.size() && d < result.stats.size(); ++d)
    if (result.stats[d].degenerate_dropped > 0) {
      degenerate += result.stats[d].degenerate_dropped;
      where += (where.empty() ? "" : ", ") + meshes_of(result.domains[d]) + " (" +
               std::to_string(result.stats[d].degenerate_dropped) + ")";
    }
  if (degenerate > 0)
    out.push_back(std::to_string(degenerate) + " degenerate triangles (two corners on one vertex) removed: " + where);
  return out;
}


// Writes `text` to a new temporary file beside `path` (mkstemp: never an existing file); "" on failure.
std::string write_temporary(const std::string& path, const std::string& text) {
  std::string tmp = path + ".tmp-XXXXXX";
  const int fd = mkstemp(tmp.data());
  if (fd < 0) return "";
  bool ok = true;
  for (std::size_t done = 0; ok && done < text.size();) {
    const ssize_t n = write(fd, text.data() + done, text.size() - done);
    ok = n > 0;
    if (ok) done += std::size_t(n);
  }
  const mode_t mask = umask(0);
  umask(mask);
  ok = fchmod(fd, 0666 & ~mask) == 0 && ok;  // mkstemp makes it private; a plain create would not
  ok = close(fd) == 0 && ok;
  if (!ok) {
    std::remove(tmp.c_str());
    return "";
  }
  return tmp;
}

// " (capped at N of M by --max-poses)" when the cap thinned the training poses, else "".
std::string capped_note(const pm::Scene& scene, const pm::BuildResult& result, const pm::BuildOptions& opt) {
  if (opt.poses.max_poses <= 0) return "";
  for (const pm::ProgressiveMesh& d : result.domains)
    if (d.skin >= 0) {
      pm::PoseOptions all = opt.poses;
      all.max_poses = 0;
      const std::size_t uncapped = pm::choose_poses(scene, d.skin, all).size();
      if (uncapped <= result.poses.size()) return "";
      return " (capped by --max-poses " + std::to_string(opt.poses.max_poses) + " from " + std::to_string(uncapped) + ")";
    }
  return "";
}

// A path that names a folder (existing, or ending in '/') cannot take a file.
bool names_folder(const std::string& path) {
  std::error_code ec;
  return path.empty() || path.back() == '/' || std::filesystem::is_directory(path, ec);
}

// Everything that shapes an output besides its input (batch mode compares it to skip up-to-date files).
struct Settings {
  pm::BuildOptions build;
  std::size_t budget_mb = 4096;
  double ratio = 0.0;
  long target_tris = -1;
  std::vector<float> lod_fractions;
  bool quiet = false, tty = false;
  bool file_line = true;  // the line "input -> output: triangles, levels, poses" (batch mode has its summary)
};

// Builds one file; errors and warnings go to `err`, each line starting "pmbuild: ". Calls
// `may_write` before the first file is created, and writes nothing if it says false. Returns the
// exit status.
int build_file(const Settings& settings, const std::string& input, const std::string& output,
               const std::string& report, std::ostream& err, const std::function<bool()>& may_write) {
  const pm::BuildOptions& opt = settings.build;
  const double ratio = settings.ratio;
  const long target_tris = settings.target_tris;
  const bool quiet = settings.quiet, tty = settings.tty;
  const std::size_t budget_mb = settings.budget_mb;
  pm::LoadOptions load_options;
  load_options.memory_budget = budget_mb << 20;
  if (names_folder(output)) {
    err << "pmbuild: " << output << ": is a folder, not a file name for the output\n";
    return 1;
  }
  if (!report.empty() && names_folder(report)) {
    err << "pmbuild: --report " << report << ": is a folder, not a file name for the report\n";
    return 1;
  }
  {
    std::error_code ec1, ec2;
    if (!report.empty() && std::filesystem::weakly_canonical(report, ec1) == std::filesystem::weakly_canonical(output, ec2)) {
      err << "pmbuild: --report and -o name the same file (" << report << ")\n";
      return 1;
    }
  }
  // Read once: a container as input is rebuilt from its finest level, but only when its
  // extension is sound (a damaged one is reported rather than silently replaced).
  auto opened = pm::open_model(input, load_options);
  if (!opened) {
    err << "pmbuild: " << opened.error().message << "\n";
    return 1;
  }
  pm::Scene* scene = &opened->scene;
  std::size_t imported_tris = 0;
  for (const pm::Primitive& p : scene->primitives) imported_tris += p.indices.size() / 3;
  if (imported_tris == 0) {
    err << "pmbuild: " << input << ": no triangles to simplify (the input has no triangle primitive that a node instances)\n";
    return 1;
  }
  // A mesh without area passes through unsimplified (with a warning), and so does a file that has
  // nothing else.
  pm::BuildOptions build = opt;
  build.memory_budget = budget_mb << 20;
  auto result = pm::build_progressive_meshes(*scene, build);
  if (tty) std::fprintf(stderr, "\r\033[K");
  if (!result) {
    err << "pmbuild: " << input << ": " << result.error().message;
    err << "\n";
    return 1;
  }

  std::vector<std::string> warnings = loss_warnings(*scene, *result);
  std::size_t tris_in = 0, tris_base = 0, levels = 0, tris_out = 0;
  for (const pm::ProgressiveMesh& d : result->domains) {
    tris_in += d.face_count();
    tris_base += d.base_face_count();
    levels += d.vsplit_count();
  }
  if (result->domains.empty()) tris_in = tris_base = imported_tris;  // all passed through
  std::vector<std::size_t> single_levels;  // --ratio / --target-tris: each domain's level
  if (ratio > 0.0 || target_tris >= 0) {
    // One budget over the whole model: the model level (one world-space error for every domain)
    // with at least the target triangle count.
    const pm::SplitOrder order(result->domains);
    const std::size_t level = ratio > 0.0 ? order.level_with_fraction(ratio) : order.level_with_triangles(std::size_t(target_tris));
    tris_out = order.triangles(level);
    const double r = ratio > 0.0 ? ratio : double(target_tris) / double(std::max<std::size_t>(tris_in, 1));
    if (level == 0 && double(tris_out) > r * double(tris_in) + 0.5) {
      // Even the coarsest model level is over the target: name the domains that stop short.
      std::string short_of;
      for (const pm::ProgressiveMesh& d : result->domains) {
        if (double(d.base_face_count()) <= r * double(d.face_count()) + 0.5) continue;
        char text[160];
        std::snprintf(text, sizeof text, "%s%s stops at %.0f%% (%zu of %zu triangles)", short_of.empty() ? "" : "; ",
                      meshes_of(d).c_str(), 100.0 * double(d.base_face_count()) / double(d.face_count()),
                      d.base_face_count(), d.face_count());
        short_of += text;
      }
      char text[128];
      std::snprintf(text, sizeof text, "the requested %.4g%% of the triangles is below the coarsest level (%zu triangles): ",
                    100.0 * r, tris_out);
      warnings.push_back(text + short_of);
    }
    single_levels = order.domain_levels(level);
  }
  std::string report_text;
  if (!report.empty()) {
    nlohmann::json j;
    j["input"] = input;
    j["output"] = output;
    j["poses"] = pm::describe_poses(*scene, result->poses);
    j["milliseconds"] = result->milliseconds;
    j["warnings"] = warnings;
    for (std::size_t di = 0; di < result->domains.size(); ++di) {
      const pm::ProgressiveMesh& d = result->domains[di];
      nlohmann::json dj;
      dj["skin"] = d.skin;
      dj["world_scale"] = result->stats[di].world_scale;
      dj["triangles_finest"] = d.face_count();
      dj["triangles_base"] = d.base_face_count();
      nlohmann::json levels_j = nlohmann::json::array();
      for (std::size_t k = 0; k <= d.vsplit_count(); ++k)
        levels_j.push_back({{"level", k},
                            {"triangles", d.base_face_count() + d.face_offsets[k]},
                            {"error", k < d.vsplit_count() ? d.errors[k] : 0.0f}});
      dj["levels"] = levels_j;
      j["domains"].push_back(dj);
    }
    // The model's levels: every domain's splits in one order (errors in world units).
    const pm::SplitOrder order(result->domains);
    nlohmann::json model_j = nlohmann::json::array();
    for (std::size_t k = 0; k <= order.max_level(); ++k)
      model_j.push_back({{"level", k}, {"triangles", order.triangles(k)}, {"error", order.error_at(k)},
                         {"domain", k < order.max_level() ? int(order.domain_of(k)) : -1}});
    j["model_levels"] = model_j;
    // Paths need not be UTF-8; JSON must be (invalid bytes become U+FFFD).
    report_text = j.dump(1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
  }

  // The output and the report are committed together or not at all: the report goes to a
  // temporary file first, then the output is written (atomically), then the report is renamed;
  // if that fails the output is removed again.
  if (!may_write()) return 1;  // interrupted: nothing written
  std::string report_tmp;
  if (!report.empty()) {
    report_tmp = write_temporary(report, report_text);
    if (report_tmp.empty()) {
      err << "pmbuild: cannot write report " << report << " (" << std::strerror(errno) << ")\n";
      return 1;
    }
  }
  pm::Expected<bool> written = true;
  if (ratio > 0.0 || target_tris >= 0) {
    written = pm::write_single_level(*scene, *result, single_levels, output);
  } else {
    pm::WriteOptions wo;
    wo.lods = settings.lod_fractions;
    written = pm::write_container(*scene, *result, output, wo);
    tris_out = tris_in;
  }
  if (!written) {
    if (!report_tmp.empty()) std::remove(report_tmp.c_str());
    err << "pmbuild: " << written.error().message << "\n";  // it names the output
    return 1;
  }
  if (!report_tmp.empty() && std::rename(report_tmp.c_str(), report.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(report_tmp.c_str());
    std::remove(output.c_str());
    err << "pmbuild: cannot write report " << report << " (" << why << "); the output was removed\n";
    return 1;
  }
  if (!quiet)
    for (const std::string& w : warnings) err << "pmbuild: warning: " << input << ": " << w << "\n";
  const std::string poses = result->poses.empty()
                                ? std::string("static meshes, bind pose only")
                                : std::to_string(result->poses.size()) + " poses (" +
                                      pm::describe_poses(*scene, result->poses) + ")";
  if (result->domains.empty()) tris_out = tris_in;  // passed through whole
  if (!quiet && settings.file_line)
    std::printf("pmbuild: %s -> %s: %zu -> %zu triangles (coarsest %zu), %zu domain(s), %zu levels, %s%s, %.0f ms\n",
                input.c_str(), output.c_str(), tris_in, tris_out, tris_base, result->domains.size(), levels,
                poses.c_str(), capped_note(*scene, *result, opt).c_str(), result->milliseconds);
  return 0;
}

int run(int argc, char** argv) {
  CLI::App app{"pmbuild: multi-pose progressive meshes for skinned glTF 2.0 models"};
  app.set_help_flag("-h,--help", "Print this help and exit");
  std::string input, output, report, lods, extremes = "all", placement = "joint", combine = "sum",
                                            weights = "optimal";
  pm::BuildOptions opt;
  double ratio = 0.0;
  long target_tris = -1;
  bool bind_only = false, no_bind = false, quiet = false;
  std::size_t budget_mb = 4096;
  std::vector<std::string> inputs, lists;
  bool force = false;
  opt.poses.max_poses = 256;
  app.add_option("-i,--input", inputs, "Input .glb/.gltf (skinned or static); several, or a folder, build each into the output folder");
  app.add_option("--list", lists, "A file naming one input per line (batch mode)");
  app.add_option("-o,--output", output, "Output .glb (progressive mesh container) or .gltf; in batch mode a folder")->required();
  app.add_flag("--force", force, "Batch mode: rebuild outputs that are up to date");
  app.add_option("--frames", opt.poses.frames_per_clip, "Training frames per animation clip")->capture_default_str()->check(CLI::Range(0, 10000));
  app.add_option("--extremes", extremes, "Extreme joint poses: all (6 poses, every joint at once), per-joint (6 per joint), none")->capture_default_str()->check(CLI::IsMember({"all", "per-joint", "none"}));
  app.add_option("--extreme-deg", opt.poses.extreme_degrees, "Rotation of the extreme poses, degrees")->capture_default_str()->check(CLI::Range(0.0f, 180.0f));
  app.add_option("--max-poses", opt.poses.max_poses, "Cap on the number of training poses (frames thinned, spread over the clips; then extremes), 0 = none")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_flag("--no-bind", no_bind, "Leave the bind pose out of the training poses");
  app.add_flag("--bind-only", bind_only, "Train on the bind pose alone (the single-pose setting of Houle and Poulin)");
  app.add_option("--placement", placement, "New vertex position: joint (one optimum over all poses) or paper (best single pose, Eq. 1)")->capture_default_str()->check(CLI::IsMember({"joint", "paper"}));
  app.add_option("--combine", combine, "Cost across poses: sum or max")->capture_default_str()->check(CLI::IsMember({"sum", "max"}));
  app.add_option("--weights", weights, "Weight interpolation t: optimal (chosen with the position), barycentric (corrected Eq. 2) or printed (Eq. 2 as printed)")->capture_default_str()->check(CLI::IsMember({"optimal", "barycentric", "printed"}));
  app.add_option("--lods", lods, "Also write discrete MSFT_lod levels at these fractions, e.g. 0.5,0.25,0.1");
  auto* ratio_opt = app.add_option("--ratio", ratio, "Write a plain skinned glTF at this fraction of the triangles instead (one budget over every domain)")->check(CLI::Range(0.0, 1.0));
  app.add_option("--target-tris", target_tris, "Write a plain skinned glTF with about N triangles instead")->check(CLI::NonNegativeNumber)->excludes(ratio_opt);
  app.add_option("--report", report, "Write triangles and error per level as JSON");
  app.add_option("--memory-budget", budget_mb, "Memory budget, MB: the input file, its external files, every array the file's counts size and the build's estimated peak (112 B per vertex and training pose, 600 B per vertex and face) must fit, or pmbuild refuses before allocating")->capture_default_str()->check(CLI::Range(std::size_t(1), std::size_t(1) << 24));
  app.add_option("--threads", opt.threads, "Threads for the build, 0 = every core (the output is the same for any count)")->capture_default_str()->check(CLI::Range(0, 1024));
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

  std::vector<float> lod_fractions;
  try {
    if (!lods.empty()) lod_fractions = parse_fractions(lods);
  } catch (const std::exception&) {
    std::cerr << "pmbuild: --lods wants fractions in (0, 1) separated by commas, got '" << lods << "'\n";
    return 1;
  }
  opt.poses.bind = !no_bind;
  opt.poses.extremes = extremes == "all" ? 6 : extremes == "per-joint" ? -1 : 0;
  if (bind_only) {
    opt.poses.bind = true;
    opt.poses.frames_per_clip = 0;
    opt.poses.extremes = 0;
    opt.poses.morphs = false;
  }
  opt.placement = placement == "joint" ? pm::Placement::kJoint : pm::Placement::kPerPose;
  opt.combine = combine == "sum" ? pm::PoseCombine::kSum : pm::PoseCombine::kMax;
  opt.weights = weights == "optimal" ? pm::WeightRule::kOptimal
                : weights == "barycentric" ? pm::WeightRule::kBarycentric : pm::WeightRule::kPrinted;
  if (inputs.empty() && lists.empty()) {
    std::cerr << "pmbuild: --input is required (pmbuild -h lists the options)\n";
    return 1;
  }
  std::error_code dir_error;
  const bool batch = inputs.size() != 1 || !lists.empty() || std::filesystem::is_directory(inputs[0], dir_error);
  if (!batch) input = inputs[0];
  const bool tty = !batch && !quiet && isatty(fileno(stderr));
  if (tty)
    opt.progress = [](std::size_t done, std::size_t most) {
      std::fprintf(stderr, "\rpmbuild: %zu collapses (of at most %zu)", done, most);
    };

  Settings settings;
  settings.build = opt;
  settings.budget_mb = budget_mb;
  settings.ratio = ratio;
  settings.target_tris = target_tris;
  settings.lod_fractions = lod_fractions;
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
  bo.parallel = opt.threads > 0 ? opt.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  bo.quiet = quiet;
  bo.force = force;
  // Every option that shapes an output, as given (an output built otherwise is rebuilt).
  std::ostringstream sig;
  sig << "frames=" << opt.poses.frames_per_clip << " extremes=" << extremes << " deg=" << opt.poses.extreme_degrees
      << " max-poses=" << opt.poses.max_poses << " bind=" << opt.poses.bind << " bind-only=" << bind_only
      << " placement=" << placement << " combine=" << combine << " weights=" << weights << " lods=" << lods
      << " ratio=" << ratio << " target-tris=" << target_tris << " budget=" << budget_mb;
  bo.signature = sig.str();
  bo.builder = std::string("pmbuild ") + PM_VERSION + ", container format " + std::to_string(pm::kFormatMajor) + "." +
               std::to_string(pm::kFormatMinor);
  if (const std::string digest = pmbuild::executable_digest(); !digest.empty()) bo.builder += ", build " + digest;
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
