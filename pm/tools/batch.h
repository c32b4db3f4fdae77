// pmbuild's batch mode: many inputs into one output folder, files in parallel, incremental.
#pragma once
#include <cstddef>
#include <functional>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

namespace pmbuild {

struct BatchJob {
  std::string input;
  std::string output;  // out_dir/<input's stem>.glb
  std::string error;   // set when the job cannot run (e.g. two inputs with one output name)
};

// One job per input file, and one per .glb/.gltf file (sorted by name) directly inside an input
// folder. Lines of each `lists` file name more inputs (blank lines and lines starting # skipped).
// A folder's contents are untrusted (an uploaded folder): an entry that is not a regular file (a
// FIFO, a folder, a device), or a symlink whose real path leaves the folder or leads nowhere, is
// skipped with a line in `warnings` naming it ("pmbuild: warning: PATH: why; skipped"). False with
// `error` set when an input or list cannot be read.
bool batch_jobs(const std::vector<std::string>& inputs, const std::vector<std::string>& lists,
                const std::string& out_dir, std::vector<BatchJob>* jobs, std::string* error,
                std::vector<std::string>* warnings);

// out_dir/pmbuild-manifest.json: output file name -> what built it last.
struct ManifestEntry {
  std::string input, options, builder;
  bool operator==(const ManifestEntry&) const = default;
};
using Manifest = std::map<std::string, ManifestEntry>;

// The manifest in `size` bytes of JSON: an object of objects whose "input", "options" and
// "builder" are strings (a missing one reads as "", so that entry is rebuilt; other fields are
// ignored). Parsed by nlohmann's SAX parser with the document gate's nesting limit
// (pm::kMaxJsonDepth), building no DOM. False with *error saying what is wrong (one line, no
// exception text): not JSON, too deep, not an object, an entry or field of the wrong type.
bool parse_manifest(const unsigned char* data, std::size_t size, Manifest* manifest, std::string* error);

// The manifest as JSON text, as parse_manifest() reads it. Every name and field must be valid
// UTF-8 (run_batch leaves out the files whose path is not); throws otherwise.
std::string manifest_text(const Manifest& manifest);

struct BatchOptions {
  int parallel = 1;       // files built at once
  std::string signature;  // the options that shape an output: a change rebuilds every file
  std::string builder;    // pmbuild's and the container format's versions and executable_digest(): a new builder rebuilds every file
  bool quiet = false;     // no progress bar, no summary (failures are still listed)
  bool force = false;     // rebuild files that are up to date
};

// A digest of the running executable (64-bit FNV-1a of /proc/self/exe, in hex), empty where it
// cannot be read: part of the builder a manifest records, so that a pmbuild built from other code
// or by another compiler rebuilds every file even where the version string is the same.
std::string executable_digest();
// The same of any file (the Python module digests its own shared object).
std::string file_digest(const std::string& path);

// Builds one job: writes its errors (on failure) or its warnings (on success) to `messages`, one
// line each naming the input, and returns an exit status. It calls `may_write` once, before it
// creates any file; false means the batch was interrupted: it writes nothing and fails.
using BuildJob = std::function<int(const BatchJob& job, std::ostream& messages, const std::function<bool()>& may_write)>;

// Builds every job with `build`, `parallel` at once. Skips a job whose output is newer than its
// input and was built with the same signature and builder (as recorded in
// out_dir/pmbuild-manifest.json). The manifest is untrusted: it is read through pm's file access
// (a regular file only, capped in size, not a FIFO, folder or device, not a symlink leading out of
// out_dir) and parse_manifest(); a damaged one is a warning ("pmbuild: warning: MANIFEST: why;
// rebuilding everything") and every job is built. It is written to a fresh temporary file
// (O_EXCL: never through a planted file or symlink) renamed into place, and removed on failure.
// A file whose path is not UTF-8 is built but not recorded (a warning says so). One failure does
// not stop the others. Each file's warnings are
// printed together when it finishes. Shows a progress bar on a terminal and ends with a summary
// naming each failure and why. Returns 1 when any job failed, else 0.
//
// SIGINT, SIGTERM and SIGHUP (those not ignored) stop the batch: no new file starts, the files
// being written are finished (renamed into place), the manifest records the files built so far,
// and pmbuild says so and exits by the signal. No temporary or partial file is left.
int run_batch(std::vector<BatchJob> jobs, const std::string& out_dir, const BatchOptions& options, const BuildJob& build);

// run_batch's phases, for a driver that builds the jobs elsewhere (python -m skelpm.batch, on a
// Dask cluster): plan_batch() reads the manifest and decides, the driver builds plan.todo and sets
// each outcome (kBuilt with its messages and built_by, or kFailed with its messages; kNotRun for
// the ones an interrupt kept from building), finish_batch() records and reports.
enum class Outcome : unsigned char { kNotRun, kBuilt, kSkipped, kFailed };
struct BatchPlan {
  Manifest manifest;                  // as read (empty when damaged or missing)
  std::vector<Outcome> outcome;       // per job: kSkipped (up to date), kFailed (job.error), kNotRun (to build)
  std::vector<std::string> messages;  // per job: its errors (failed) or warnings (built), "pmbuild: " lines
  std::vector<std::string> built_by;  // per job: the builder that built it ("": options.builder)
  std::vector<std::size_t> todo;      // the jobs to build, in order
  std::size_t warned = 0;             // files built with warnings
};

// Creates out_dir and plans every job (the manifest's damage is a warning on `err`). False, with
// the error on `err`, when out_dir cannot be created.
bool plan_batch(const std::vector<BatchJob>& jobs, const std::string& out_dir, const BatchOptions& options,
                BatchPlan* plan, std::ostream& err);

// Records every built file in the manifest (a failed one's entry goes; one not built keeps its
// own) and writes it, prints the summary line on `out` and the failures on `err`. Returns 1 when
// any job failed, else 0.
int finish_batch(const std::vector<BatchJob>& jobs, const std::string& out_dir, const BatchOptions& options,
                 BatchPlan& plan, std::ostream& out, std::ostream& err);

// The progress bar's text: "pmbuild: [#####.....] 12/40 files, 1 failed".
std::string progress_text(std::size_t done, std::size_t total, std::size_t failed);

}  // namespace pmbuild
