// pmbuild's batch mode: many inputs into one output folder, files in parallel, incremental.
#pragma once
#include <functional>
#include <iosfwd>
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
// False with `error` set when an input or list cannot be read.
bool batch_jobs(const std::vector<std::string>& inputs, const std::vector<std::string>& lists,
                const std::string& out_dir, std::vector<BatchJob>* jobs, std::string* error);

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

// Builds one job: writes its errors (on failure) or its warnings (on success) to `messages`, one
// line each naming the input, and returns an exit status. It calls `may_write` once, before it
// creates any file; false means the batch was interrupted: it writes nothing and fails.
using BuildJob = std::function<int(const BatchJob& job, std::ostream& messages, const std::function<bool()>& may_write)>;

// Builds every job with `build`, `parallel` at once. Skips a job whose output is newer than its
// input and was built with the same signature and builder (as recorded in
// out_dir/pmbuild-manifest.json). One failure does not stop the others. Each file's warnings are
// printed together when it finishes. Shows a progress bar on a terminal and ends with a summary
// naming each failure and why. Returns 1 when any job failed, else 0.
//
// SIGINT, SIGTERM and SIGHUP (those not ignored) stop the batch: no new file starts, the files
// being written are finished (renamed into place), the manifest records the files built so far,
// and pmbuild says so and exits by the signal. No temporary or partial file is left.
int run_batch(std::vector<BatchJob> jobs, const std::string& out_dir, const BatchOptions& options, const BuildJob& build);

}  // namespace pmbuild
