// One file through pmbuild: load, build, write. Shared by pmbuild (single-file and batch mode) and
// the Python module (skelpm.build), so both print and raise the same messages.
#pragma once
#include <cstddef>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "pm/build.h"

namespace pmbuild {

// Everything that shapes an output besides its input (batch mode compares it to skip up-to-date files).
struct Settings {
  pm::BuildOptions build;
  std::size_t budget_mb = 4096;
  double ratio = 0.0;
  long target_tris = -1;
  std::vector<float> lod_fractions;
  bool streamable = false;
  bool quiet = false, tty = false;
  bool file_line = true;  // the line "input -> output: triangles, levels, poses" (batch mode has its summary)
  bool keep_report = false;  // FileSummary::report holds the --report JSON even without a report file
};

// pmbuild's options as its command line gives them (the Python module passes the same), before
// they are mapped to Settings.
struct Options {
  int frames = 8;
  std::string extremes = "all";  // all, per-joint, none
  float extreme_deg = 15.0f;
  int max_poses = 256;
  bool no_bind = false, bind_only = false;
  std::string placement = "joint";  // joint, paper
  std::string combine = "sum";      // sum, max
  std::string weights = "optimal";  // optimal, barycentric, printed
  std::string lods;                 // fractions in (0, 1) separated by commas, or ""
  bool streamable = false;          // format 3.0 (WriteOptions::streamable)
  double ratio = 0.0;
  long target_tris = -1;
  std::size_t budget_mb = 4096;
  int threads = 0;
};

// The Settings `options` ask for (quiet, tty and file_line left as they are). False with *error
// (pmbuild's message without its prefix) for a --lods that is not a list of fractions.
bool settings_of(const Options& options, Settings* settings, std::string* error);

// Batch mode: every option that shapes an output, as given (an output built otherwise is rebuilt).
std::string batch_signature(const Options& options);

// Batch mode: "pmbuild VERSION, container format MAJOR.MINOR" and ", build DIGEST" when `digest`
// is not empty (batch.h's executable_digest() for pmbuild, file_digest() of the module for Python).
std::string builder_text(const std::string& digest);

// What one build made: the figures of pmbuild's line and report, as data.
struct FileSummary {
  std::string input, output;
  std::size_t triangles_in = 0;        // the finest level (every domain; a file passed through: as imported)
  std::size_t triangles_out = 0;       // written: triangles_in for a container, the level's for --ratio/--target-tris
  std::size_t triangles_coarsest = 0;  // the base meshes
  std::size_t domains = 0, levels = 0, poses = 0;
  std::string pose_text;               // "32 poses (bind + 8 frames x 3 clips + ...)" or "static meshes, bind pose only"
  std::string capped;                  // " (capped by --max-poses N from M)" or ""
  std::vector<std::string> warnings;   // as pmbuild prints them after "pmbuild: warning: INPUT: "
  double load_ms = 0.0, build_ms = 0.0, write_ms = 0.0, total_ms = 0.0;
  std::string report;                  // the --report JSON text, when a report was asked for or keep_report
  std::string line;                    // pmbuild's line for this file, without the newline
};

// Builds one file; errors and warnings go to `err`, each line starting "pmbuild: ". Calls
// `may_write` before the first file is created, and writes nothing if it says false. Returns the
// exit status; on success fills `summary` when given.
int build_file(const Settings& settings, const std::string& input, const std::string& output,
               const std::string& report, std::ostream& err, const std::function<bool()>& may_write,
               FileSummary* summary = nullptr);

}  // namespace pmbuild
