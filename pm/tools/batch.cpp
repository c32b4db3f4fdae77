// pmbuild's batch mode (see batch.h).
#include "batch.h"

#include <fcntl.h>
#include <pthread.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "pm/file_access.h"

namespace fs = std::filesystem;

namespace pmbuild {
namespace {

constexpr const char* kManifest = "pmbuild-manifest.json";

bool is_model(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext == ".glb" || ext == ".gltf";
}

// A manifest larger than this is damaged, not read (an entry takes a few hundred bytes).
constexpr std::uint64_t kMaxManifestBytes = std::uint64_t(64) << 20;

// `text` for a one-line message: JSON-quoted (control characters escaped), cut after 80 bytes.
std::string quoted(std::string text) {
  if (text.size() > 80) {
    std::size_t cut = 80;
    while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;  // a whole UTF-8 character
    text = text.substr(0, cut) + "...";
  }
  return nlohmann::json(text).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

// True when `text` is valid UTF-8 as nlohmann's writer sees it (it throws on anything else).
bool is_utf8(const std::string& text) {
  try {
    (void)nlohmann::json(text).dump();
    return true;
  } catch (const nlohmann::json::exception&) {
    return false;
  }
}

// nlohmann's SAX events into a Manifest. Depth: the arrays/objects open around an event, checked
// at each event (as the document gate does); past kMaxJsonDepth, or at the first value of the
// wrong type, the parse stops with `error` set.
class ManifestEvents : public nlohmann::json_sax<nlohmann::json> {
 public:
  explicit ManifestEvents(Manifest& manifest) : manifest_(manifest) {}
  std::string error;

  bool null() override { return scalar("null"); }
  bool boolean(bool) override { return scalar("a boolean"); }
  bool number_integer(number_integer_t) override { return scalar("a number"); }
  bool number_unsigned(number_unsigned_t) override { return scalar("a number"); }
  bool number_float(number_float_t, const string_t&) override { return scalar("a number"); }
  bool binary(binary_t&) override { return scalar("binary"); }  // (JSON text has none)
  bool string(string_t& v) override {
    if (!deep_enough()) return false;
    if (depth_ == 2 && field_) {
      *field_ = v;
      return true;
    }
    return scalar("a string");
  }
  bool start_object(std::size_t) override { return open(true); }
  bool start_array(std::size_t) override { return open(false); }
  bool end_object() override { return --depth_, true; }
  bool end_array() override { return --depth_, true; }
  bool key(string_t& k) override {
    if (!deep_enough()) return false;
    if (depth_ == 1) {
      name_ = k;
      entry_ = &(manifest_[k] = ManifestEntry{});  // a name given twice: the last counts
    } else if (depth_ == 2) {
      field_name_ = k;
      field_ = k == "input" ? &entry_->input : k == "options" ? &entry_->options : k == "builder" ? &entry_->builder : nullptr;
    }
    return true;
  }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception& e) override {
    if (error.empty()) {
      error = e.what();
      if (error.rfind("[json.exception.", 0) == 0 && error.find("] ") != std::string::npos)
        error = error.substr(error.find("] ") + 2);  // the library's id is no news to the user
      if (!is_utf8(error)) {  // "last read: '...'" may hold the offending bytes
        std::string clean;
        for (char c : error) {
          char hex[8];
          std::snprintf(hex, sizeof hex, "\\x%02X", unsigned(static_cast<unsigned char>(c)));
          clean += static_cast<unsigned char>(c) < 0x80 ? std::string(1, c) : std::string(hex);
        }
        error = clean;
      }
    }
    return false;
  }

 private:
  bool deep_enough() {
    if (depth_ > pm::kMaxJsonDepth) return fail(pm::json_too_deep_message());
    return true;
  }
  bool fail(const std::string& message) {
    if (error.empty()) error = message;
    return false;
  }
  // A value that is not a string (or an unknown field's string): wrong where a string or an
  // object must be, ignored inside an unknown field.
  bool scalar(const char* what) {
    if (!deep_enough()) return false;
    return wrong(what);
  }
  bool wrong(const char* what) {
    if (depth_ == 0) return fail(std::string("the manifest is ") + what + ", not a JSON object");
    if (depth_ == 1) return fail("entry " + quoted(name_) + " is " + what + ", not an object");
    if (depth_ == 2 && field_) return fail("entry " + quoted(name_) + ": " + quoted(field_name_) + " is " + what + ", not a string");
    return true;  // an unknown field's value
  }
  bool open(bool object) {
    if (!deep_enough()) return false;
    if (depth_ == 0 && !object) return wrong("an array");
    if ((depth_ == 1 && !object) || (depth_ == 2 && field_)) {
      if (!wrong(object ? "an object" : "an array")) return false;
    }
    ++depth_;
    return true;
  }

  Manifest& manifest_;
  std::size_t depth_ = 0;
  std::string name_, field_name_;      // the entry being read, its field
  ManifestEntry* entry_ = nullptr;
  std::string* field_ = nullptr;       // the known field being read (depth 2), else nullptr
};

// What is wrong with `dir`'s manifest ("" = nothing; it is read into *manifest). A missing
// manifest is no damage: the first run has none.
std::string read_manifest(const fs::path& dir, Manifest* manifest) {
  const fs::path path = dir / kManifest;
  struct stat st {};
  if (lstat(path.c_str(), &st) != 0) return errno == ENOENT ? "" : std::string("cannot stat (") + std::strerror(errno) + ")";
  std::string real;
  try {
    real = pm::InputFolder(dir.string()).regular_file_inside(path.string());
  } catch (const std::exception& e) {
    return e.what();
  }
  auto bytes = pm::read_input_file(real, kMaxManifestBytes);  // regular files only, never blocking
  if (!bytes) {
    const std::string& m = bytes.error().message;
    return m.rfind(real + ": ", 0) == 0 ? m.substr(real.size() + 2) : m;
  }
  std::string error;
  if (!parse_manifest(bytes->data(), bytes->size(), manifest, &error)) {
    manifest->clear();
    return error;
  }
  return "";
}

// Writes `text` to a new temporary file in `dir` (O_CREAT | O_EXCL | O_NOFOLLOW, a fresh random
// name: never an existing file, symlink or FIFO) and renames it to the manifest. Nothing is left
// behind on failure; "" on success, else why.
std::string write_manifest(const fs::path& dir, const std::string& text) {
  std::uint64_t seed = std::uint64_t(std::chrono::steady_clock::now().time_since_epoch().count()) ^
                       (std::uint64_t(getpid()) << 32);
  std::string tmp;
  int fd = -1;
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    char suffix[17];
    std::snprintf(suffix, sizeof suffix, "%016llx", static_cast<unsigned long long>(seed));
    tmp = (dir / (std::string(kManifest) + ".tmp-" + std::string(suffix, 8))).string();
    fd = open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC | O_NOCTTY, 0666);
    if (fd < 0 && errno != EEXIST) return std::strerror(errno);
  }
  if (fd < 0) return "no fresh temporary name";
  std::string why;
  for (std::size_t done = 0; why.empty() && done < text.size();) {
    const ssize_t n = write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) why = n < 0 ? std::strerror(errno) : "short write";
    else done += std::size_t(n);
  }
  if (close(fd) != 0 && why.empty()) why = std::strerror(errno);
  if (why.empty() && std::rename(tmp.c_str(), (dir / kManifest).c_str()) != 0) why = std::strerror(errno);
  if (!why.empty()) unlink(tmp.c_str());
  return why;
}

bool up_to_date(const BatchJob& job, const Manifest& manifest, const std::string& signature,
                const std::string& builder) {
  const std::string name = fs::path(job.output).filename().string();
  auto it = manifest.find(name);
  if (it == manifest.end() || it->second.options != signature || it->second.builder != builder ||
      it->second.input != job.input)
    return false;
  std::error_code e1, e2;
  const auto out_time = fs::last_write_time(job.output, e1), in_time = fs::last_write_time(job.input, e2);
  return !e1 && !e2 && out_time > in_time;
}

// Blocks SIGINT, SIGTERM and SIGHUP in this thread and (by inheritance) every thread it starts,
// so that none lands while a file is being written: only wait_ms() takes them. Signals ignored
// at the start (nohup, a background job) stay ignored.
class StopSignals {
 public:
  StopSignals() {
    sigemptyset(&set_);
    for (int s : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction now;
      if (sigaction(s, nullptr, &now) == 0 && now.sa_handler != SIG_IGN) sigaddset(&set_, s);
    }
    pthread_sigmask(SIG_BLOCK, &set_, &old_);
  }
  ~StopSignals() { pthread_sigmask(SIG_SETMASK, &old_, nullptr); }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

  // The signal that arrived within `ms` milliseconds, or 0.
  int wait_ms(int ms) const {
    const timespec limit{0, long(ms) * 1000000L};
    const int s = sigtimedwait(&set_, nullptr, &limit);
    return s > 0 ? s : 0;
  }

  // Ends the process by `signal`'s default action, so a calling shell or make sees the interrupt.
  [[noreturn]] static void exit_by(int sig) {
    std::fflush(stdout);
    std::fflush(stderr);
    std::signal(sig, SIG_DFL);
    sigset_t one;
    sigemptyset(&one);
    sigaddset(&one, sig);
    raise(sig);  // pending here until unblocked
    pthread_sigmask(SIG_UNBLOCK, &one, nullptr);
    _exit(128 + sig);
  }

 private:
  sigset_t set_, old_;
};

const char* signal_name(int sig) {
  return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : sig == SIGHUP ? "SIGHUP" : "a signal";
}

void draw_bar(std::size_t done, std::size_t total, std::size_t failed) {
  std::fprintf(stderr, "\r%s", progress_text(done, total, failed).c_str());
  std::fflush(stderr);
}

}  // namespace

std::string progress_text(std::size_t done, std::size_t total, std::size_t failed) {
  constexpr int kWidth = 30;
  const int filled = total ? int(kWidth * done / total) : kWidth;
  std::string text = "pmbuild: [" + std::string(std::size_t(filled), '#') + std::string(std::size_t(kWidth - filled), '.') +
                     "] " + std::to_string(done) + "/" + std::to_string(total) + " files";
  if (failed) text += ", " + std::to_string(failed) + " failed";
  return text;
}

std::string executable_digest() { return file_digest("/proc/self/exe"); }

std::string file_digest(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return "";
  uint64_t h = 14695981039346656037ull;
  std::vector<char> buf(1 << 16);
  while (f.read(buf.data(), std::streamsize(buf.size())) || f.gcount() > 0) {
    for (std::streamsize i = 0; i < f.gcount(); ++i) h = (h ^ uint8_t(buf[std::size_t(i)])) * 1099511628211ull;
    if (f.eof()) break;
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

bool parse_manifest(const unsigned char* data, std::size_t size, Manifest* manifest, std::string* error) {
  manifest->clear();
  if (size == 0) {
    *error = "empty file";
    return false;
  }
  ManifestEvents events(*manifest);
  if (nlohmann::json::sax_parse(data, data + size, &events) && events.error.empty()) return true;
  *error = events.error.empty() ? "cannot be parsed" : events.error;
  manifest->clear();
  return false;
}

std::string manifest_text(const Manifest& manifest) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [name, e] : manifest) j[name] = {{"input", e.input}, {"options", e.options}, {"builder", e.builder}};
  return j.dump(1) + "\n";
}

bool batch_jobs(const std::vector<std::string>& inputs, const std::vector<std::string>& lists,
                const std::string& out_dir, std::vector<BatchJob>* jobs, std::string* error,
                std::vector<std::string>* warnings) {
  std::vector<std::string> all = inputs;
  for (const std::string& list : lists) {
    std::ifstream f(list);
    if (!f) {
      *error = "cannot read the input list " + list;
      return false;
    }
    for (std::string line; std::getline(f, line);) {
      while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
      if (!line.empty() && line[0] != '#') all.push_back(line);
    }
  }
  std::vector<std::string> files;
  for (const std::string& in : all) {
    std::error_code ec;
    if (fs::is_directory(in, ec)) {
      // The folder's entries are untrusted: only regular files, and a symlink only when its real
      // path stays inside the folder (the builds then read the files by the paths listed here).
      std::optional<pm::InputFolder> folder;
      try {
        folder.emplace(in);
      } catch (const std::exception& e) {
        *error = e.what();
        return false;
      }
      std::vector<std::string> found;
      fs::directory_iterator it(in, ec), end;
      for (; !ec && it != end; it.increment(ec)) {
        const fs::path& p = it->path();
        if (!is_model(p)) continue;
        try {
          folder->regular_file_inside(p.string());
        } catch (const std::exception& e) {
          warnings->push_back("pmbuild: warning: " + p.string() + ": " + e.what() + "; skipped");
          continue;
        }
        found.push_back(p.string());
      }
      if (ec) {
        *error = "cannot list the folder " + in + ": " + ec.message();
        return false;
      }
      std::sort(found.begin(), found.end());
      files.insert(files.end(), found.begin(), found.end());
    } else {
      files.push_back(in);  // a missing or bad file fails as its own job
    }
  }
  if (files.empty()) {
    *error = "no .glb or .gltf file to build in " + (inputs.empty() ? std::string("the lists") : inputs[0]);
    return false;
  }
  std::map<std::string, std::string> taken;  // output -> the input that has it
  for (const std::string& in : files) {
    BatchJob job;
    job.input = in;
    job.output = (fs::path(out_dir) / (fs::path(in).stem().string() + ".glb")).string();
    auto [it, fresh] = taken.emplace(job.output, in);
    if (!fresh) job.error = "its output " + job.output + " is also " + it->second + "'s (same file name)";
    jobs->push_back(job);
  }
  return true;
}

bool plan_batch(const std::vector<BatchJob>& jobs, const std::string& out_dir, const BatchOptions& options,
                BatchPlan* plan, std::ostream& err) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (!fs::is_directory(out_dir)) {
    err << "pmbuild: cannot create the output folder " << out_dir << (ec ? ": " + ec.message() : "") << "\n";
    return false;
  }
  const std::string manifest_path = (fs::path(out_dir) / kManifest).string();
  Manifest& manifest = plan->manifest;
  manifest.clear();
  if (const std::string damage = read_manifest(out_dir, &manifest); !damage.empty()) {
    manifest.clear();  // anything it held is doubtful: every file is built
    if (!options.quiet) err << "pmbuild: warning: " << manifest_path << ": " << damage << "; rebuilding everything\n";
  }
  plan->messages.assign(jobs.size(), "");
  plan->outcome.assign(jobs.size(), Outcome::kNotRun);
  plan->built_by.assign(jobs.size(), "");
  plan->todo.clear();
  plan->warned = 0;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (!jobs[i].error.empty()) {
      plan->outcome[i] = Outcome::kFailed;
      plan->messages[i] = jobs[i].error;
    } else if (!options.force && up_to_date(jobs[i], manifest, options.signature, options.builder)) {
      plan->outcome[i] = Outcome::kSkipped;
    } else {
      plan->todo.push_back(i);
    }
  }
  return true;
}

int run_batch(std::vector<BatchJob> jobs, const std::string& out_dir, const BatchOptions& options, const BuildJob& build) {
  BatchPlan plan;
  if (!plan_batch(jobs, out_dir, options, &plan, std::cerr)) return 1;
  std::vector<std::string>& messages = plan.messages;
  std::vector<Outcome>& outcome = plan.outcome;
  const std::vector<std::size_t>& todo = plan.todo;

  StopSignals stop;  // before any worker starts: they inherit the mask
  const bool bar = !options.quiet && isatty(fileno(stderr));
  std::mutex mutex;  // guards the counts below, the outcomes and the terminal
  std::condition_variable finished_writing;
  std::size_t done = jobs.size() - todo.size(), failed = 0, warned = 0, writing = 0;
  for (Outcome o : outcome) failed += o == Outcome::kFailed;
  int running = 0, stop_signal = 0;
  if (bar) draw_bar(done, jobs.size(), failed);
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t k; (k = next.fetch_add(1)) < todo.size();) {
      const std::size_t i = todo[k];
      std::ostringstream text;
      bool wrote = false;
      auto may_write = [&] {
        std::lock_guard<std::mutex> lock(mutex);
        if (stop_signal) return false;
        ++writing;
        return wrote = true;
      };
      int status = 1;
      try {
        status = build(jobs[i], text, may_write);
      } catch (const std::exception& e) {
        text << "pmbuild: " << e.what() << "\n";
      }
      std::lock_guard<std::mutex> lock(mutex);
      if (stop_signal && !wrote) break;  // stopped before it wrote anything: not built
      outcome[i] = status == 0 ? Outcome::kBuilt : Outcome::kFailed;
      messages[i] = text.str();
      if (status != 0 && messages[i].empty()) messages[i] = "failed with no message";
      ++done;
      failed += status != 0;
      if (status == 0 && !messages[i].empty()) {  // its warnings, together, above the bar
        ++warned;
        if (bar) std::fputs("\r\033[K", stderr);
        std::fputs(messages[i].c_str(), stderr);
        if (messages[i].back() != '\n') std::fputc('\n', stderr);
      }
      if (bar) draw_bar(done, jobs.size(), failed);
      if (wrote) {
        --writing;
        finished_writing.notify_all();
      }
    }
    std::lock_guard<std::mutex> lock(mutex);
    --running;
  };
  std::vector<std::thread> pool;
  running = std::min<int>(std::max(options.parallel, 1), int(todo.size()));
  for (int t = 0; t < running; ++t) pool.emplace_back(worker);
  int stopped_by = 0;
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (running == 0) break;
    }
    if ((stopped_by = stop.wait_ms(20))) break;
  }
  std::unique_lock<std::mutex> lock(mutex);
  if (stopped_by) {
    // No file starts now; the ones being written finish (their outputs are whole). The builds
    // still running write nothing and end with the process.
    stop_signal = stopped_by;
    finished_writing.wait(lock, [&] { return writing == 0; });
  } else {
    lock.unlock();
    for (std::thread& t : pool) t.join();
    lock.lock();
  }
  if (bar) std::fprintf(stderr, "\r\033[K");

  plan.warned = warned;
  const int status = finish_batch(jobs, out_dir, options, plan, std::cout, std::cerr);
  std::size_t not_built = 0;
  for (Outcome o : outcome) not_built += o == Outcome::kNotRun;
  if (stopped_by) {
    std::cerr << "pmbuild: interrupted by " << signal_name(stopped_by) << ": " << not_built << " of " << jobs.size()
              << " file(s) not built (the finished ones are recorded; run again to build the rest)\n";
    StopSignals::exit_by(stopped_by);
  }
  return status;
}

int finish_batch(const std::vector<BatchJob>& jobs, const std::string& out_dir, const BatchOptions& options,
                 BatchPlan& plan, std::ostream& out, std::ostream& err) {
  Manifest& manifest = plan.manifest;
  const std::vector<Outcome>& outcome = plan.outcome;
  const std::vector<std::string>& messages = plan.messages;
  const std::string manifest_path = (fs::path(out_dir) / kManifest).string();
  const std::size_t warned = plan.warned;
  std::size_t failed = 0;
  for (Outcome o : outcome) failed += o == Outcome::kFailed;
  std::size_t built = 0, skipped = 0, not_built = 0;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const std::string name = fs::path(jobs[i].output).filename().string();
    if (outcome[i] == Outcome::kBuilt) {
      ++built;
      if (is_utf8(name) && is_utf8(jobs[i].input)) {
        manifest[name] = {jobs[i].input, options.signature, plan.built_by[i].empty() ? options.builder : plan.built_by[i]};
      } else {
        manifest.erase(name);  // JSON holds UTF-8 only: rebuilt on every run
        if (!options.quiet)
          err << "pmbuild: warning: " << jobs[i].input
                    << ": its path is not UTF-8, so the manifest cannot record it (it is rebuilt on every run)\n";
      }
    } else if (outcome[i] == Outcome::kSkipped) {
      ++skipped;
    } else if (outcome[i] == Outcome::kFailed) {
      manifest.erase(name);
    } else {
      ++not_built;  // its output, if any, is untouched: its entry stays
    }
  }
  std::string why;
  try {
    why = write_manifest(out_dir, manifest_text(manifest));
  } catch (const std::exception& e) {  // (every string in it is UTF-8: not expected)
    why = e.what();
  }
  if (!why.empty()) err << "pmbuild: cannot write " << manifest_path << " (" << why << "; the next run rebuilds every file)\n";
  if (!options.quiet) {
    out << "pmbuild: " << jobs.size() << " file(s): " << built << " built, " << skipped << " up to date, " << failed
        << " failed";
    if (warned) out << ", " << warned << " with warnings";
    if (not_built) out << ", " << not_built << " not built";
    out << "\n";
    out.flush();
  }
  if (failed) {
    err << "pmbuild: failed:\n";
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      if (outcome[i] != Outcome::kFailed) continue;
      std::string m = messages[i];
      while (!m.empty() && m.back() == '\n') m.pop_back();
      if (m.rfind("pmbuild: ", 0) == 0) m = m.substr(9);
      if (m.rfind(jobs[i].input + ": ", 0) == 0) m = m.substr(jobs[i].input.size() + 2);
      err << "  " << jobs[i].input << ": " << m << "\n";
    }
  }
  return failed ? 1 : 0;
}

}  // namespace pmbuild
