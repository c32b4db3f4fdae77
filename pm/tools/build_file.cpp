// One file through pmbuild (see build_file.h).
#include "build_file.h"

#include <unistd.h>

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "pm/container.h"
#include "pm/gltf_import.h"
#include "pm/split_order.h"

namespace pmbuild {
namespace {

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

}  // namespace

bool settings_of(const Options& o, Settings* settings, std::string* error) {
  Settings& s = *settings;
  try {
    s.lod_fractions = o.lods.empty() ? std::vector<float>{} : parse_fractions(o.lods);
  } catch (const std::exception&) {
    *error = "--lods wants fractions in (0, 1) separated by commas, got '" + o.lods + "'";
    return false;
  }
  s.streamable = o.streamable;
  pm::BuildOptions& opt = s.build;
  opt.poses.frames_per_clip = o.frames;
  opt.poses.extreme_degrees = o.extreme_deg;
  opt.poses.max_poses = o.max_poses;
  opt.poses.bind = !o.no_bind;
  opt.poses.extremes = o.extremes == "all" ? 6 : o.extremes == "per-joint" ? -1 : 0;
  if (o.bind_only) {
    opt.poses.bind = true;
    opt.poses.frames_per_clip = 0;
    opt.poses.extremes = 0;
    opt.poses.morphs = false;
  }
  opt.placement = o.placement == "joint" ? pm::Placement::kJoint : pm::Placement::kPerPose;
  opt.combine = o.combine == "sum" ? pm::PoseCombine::kSum : pm::PoseCombine::kMax;
  opt.weights = o.weights == "optimal" ? pm::WeightRule::kOptimal
                : o.weights == "barycentric" ? pm::WeightRule::kBarycentric : pm::WeightRule::kPrinted;
  opt.threads = o.threads;
  s.budget_mb = o.budget_mb;
  s.ratio = o.ratio;
  s.target_tris = o.target_tris;
  return true;
}

std::string batch_signature(const Options& o) {
  Settings s;
  std::string ignored;
  settings_of(o, &s, &ignored);
  const pm::PoseOptions& poses = s.build.poses;
  std::ostringstream sig;
  sig << "frames=" << poses.frames_per_clip << " extremes=" << o.extremes << " deg=" << poses.extreme_degrees
      << " max-poses=" << poses.max_poses << " bind=" << poses.bind << " bind-only=" << o.bind_only
      << " placement=" << o.placement << " combine=" << o.combine << " weights=" << o.weights << " lods=" << o.lods
      << " streamable=" << o.streamable      << " ratio=" << o.ratio << " target-tris=" << o.target_tris << " budget=" << o.budget_mb;
  return sig.str();
}

std::string builder_text(const std::string& digest) {
  std::string b = std::string("pmbuild ") + PM_VERSION + ", container format " + std::to_string(pm::kFormatMajor) + "." +
                  std::to_string(pm::kFormatMinor);
  if (!digest.empty()) b += ", build " + digest;
  return b;
}

int build_file(const Settings& settings, const std::string& input, const std::string& output,
               const std::string& report, std::ostream& err, const std::function<bool()>& may_write,
               FileSummary* summary) {
  using Clock = std::chrono::steady_clock;
  const auto ms_since = [](Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
  };
  const Clock::time_point started = Clock::now();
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
  const double load_ms = ms_since(started);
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
  if (!report.empty() || (summary && settings.keep_report)) {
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
  const Clock::time_point writing = Clock::now();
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
    wo.streamable = settings.streamable;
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
  const std::string capped = capped_note(*scene, *result, opt);
  char head[64];
  std::snprintf(head, sizeof head, "%zu -> %zu triangles (coarsest %zu), ", tris_in, tris_out, tris_base);
  char tail[64];
  std::snprintf(tail, sizeof tail, ", %.0f ms", result->milliseconds);
  const std::string line = "pmbuild: " + input + " -> " + output + ": " + head + std::to_string(result->domains.size()) +
                           " domain(s), " + std::to_string(levels) + " levels, " + poses + capped + tail;
  if (!quiet && settings.file_line) std::printf("%s\n", line.c_str());
  if (summary) {
    FileSummary& s = *summary;
    s.input = input;
    s.output = output;
    s.triangles_in = tris_in;
    s.triangles_out = tris_out;
    s.triangles_coarsest = tris_base;
    s.domains = result->domains.size();
    s.levels = levels;
    s.poses = result->poses.size();
    s.pose_text = poses;
    s.capped = capped;
    s.warnings = std::move(warnings);
    s.load_ms = load_ms;
    s.build_ms = result->milliseconds;
    s.write_ms = ms_since(writing);
    s.total_ms = ms_since(started);
    s.report = std::move(report_text);
    s.line = line;
  }
  return 0;
}

}  // namespace pmbuild
