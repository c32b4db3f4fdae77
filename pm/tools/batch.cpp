// pmbuild's batch mode (see batch.h).
#include "batch.h"

#include <pthread.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

namespace fs = std::filesystem;

namespace pmbuild {
namespace {

constexpr const char* kManifest = "pmbuild-manifest.json";

bool is_model(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext == ".glb" || ext == ".gltf";
}

// out_dir/pmbuild-manifest.json: output file name -> {input, options, builder} of its last build.
nlohmann::json read_manifest(const fs::path& dir) {
  std::ifstream f(dir / kManifest);
  if (!f) return nlohmann::json::object();
  nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
  return j.is_object() ? j : nlohmann::json::object();
}

bool write_manifest(const fs::path& dir, const nlohmann::json& j) {
  const fs::path tmp = dir / (std::string(kManifest) + ".tmp");
  {
    std::ofstream f(tmp);
    f << j.dump(1) << "\n";
    if (!f) return false;
  }
  std::error_code ec;
  fs::rename(tmp, dir / kManifest, ec);
  return !ec;
}

bool up_to_date(const BatchJob& job, const nlohmann::json& manifest, const std::string& signature,
                const std::string& builder) {
  const std::string name = fs::path(job.output).filename().string();
  auto it = manifest.find(name);
  if (it == manifest.end() || !it->is_object() || it->value("options", "") != signature ||
      it->value("builder", "") != builder ||
      it->value("input", "") != job.input)
    return false;
  std::error_code e1, e2;
  const auto out_time = fs::last_write_time(job.output, e1), in_time = fs::last_write_time(job.input, e2);
  return !e1 && !e2 && out_time > in_time;
}

enum class Outcome : uint8_t { kNotRun, kBuilt, kSkipped, kFailed };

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
  constexpr int kWidth = 30;
  const int filled = total ? int(kWidth * done / total) : kWidth;
  std::fprintf(stderr, "\rpmbuild: [%s%s] %zu/%zu files", std::string(std::size_t(filled), '#').c_str(),
               std::string(std::size_t(kWidth - filled), '.').c_str(), done, total);
  if (failed) std::fprintf(stderr, ", %zu failed", failed);
  std::fflush(stderr);
}

}  // namespace

std::string executable_digest() {
  std::ifstream f("/proc/self/exe", std::ios::binary);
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

bool batch_jobs(const std::vector<std::string>& inputs, const std::vector<std::string>& lists,
                const std::string& out_dir, std::vector<BatchJob>* jobs, std::string* error) {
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
      std::vector<std::string> found;
      for (const fs::directory_entry& e : fs::directory_iterator(in, ec))
        if (e.is_regular_file(ec) && is_model(e.path())) found.push_back(e.path().string());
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

int run_batch(std::vector<BatchJob> jobs, const std::string& out_dir, const BatchOptions& options, const BuildJob& build) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (!fs::is_directory(out_dir)) {
    std::cerr << "pmbuild: cannot create the output folder " << out_dir << (ec ? ": " + ec.message() : "") << "\n";
    return 1;
  }
  nlohmann::json manifest = read_manifest(out_dir);
  std::vector<std::string> messages(jobs.size());
  std::vector<Outcome> outcome(jobs.size(), Outcome::kNotRun);
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (!jobs[i].error.empty()) {
      outcome[i] = Outcome::kFailed;
      messages[i] = jobs[i].error;
    } else if (!options.force && up_to_date(jobs[i], manifest, options.signature, options.builder)) {
      outcome[i] = Outcome::kSkipped;
    } else {
      todo.push_back(i);
    }
  }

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

  std::size_t built = 0, skipped = 0, not_built = 0;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const std::string name = fs::path(jobs[i].output).filename().string();
    if (outcome[i] == Outcome::kBuilt) {
      ++built;
      manifest[name] = {{"input", jobs[i].input}, {"options", options.signature}, {"builder", options.builder}};
    } else if (outcome[i] == Outcome::kSkipped) {
      ++skipped;
    } else if (outcome[i] == Outcome::kFailed) {
      manifest.erase(name);
    } else {
      ++not_built;  // its output, if any, is untouched: its entry stays
    }
  }
  if (!write_manifest(out_dir, manifest))
    std::cerr << "pmbuild: cannot write " << (fs::path(out_dir) / kManifest).string()
              << " (the next run rebuilds every file)\n";
  if (!options.quiet) {
    std::printf("pmbuild: %zu file(s): %zu built, %zu up to date, %zu failed", jobs.size(), built, skipped, failed);
    if (warned) std::printf(", %zu with warnings", warned);
    if (not_built) std::printf(", %zu not built", not_built);
    std::printf("\n");
  }
  if (failed) {
    std::cerr << "pmbuild: failed:\n";
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      if (outcome[i] != Outcome::kFailed) continue;
      std::string m = messages[i];
      while (!m.empty() && m.back() == '\n') m.pop_back();
      if (m.rfind("pmbuild: ", 0) == 0) m = m.substr(9);
      if (m.rfind(jobs[i].input + ": ", 0) == 0) m = m.substr(jobs[i].input.size() + 2);
      std::cerr << "  " << jobs[i].input << ": " << m << "\n";
    }
  }
  if (stopped_by) {
    std::cerr << "pmbuild: interrupted by " << signal_name(stopped_by) << ": " << not_built << " of " << jobs.size()
              << " file(s) not built (the finished ones are recorded; run again to build the rest)\n";
    StopSignals::exit_by(stopped_by);
  }
  return failed ? 1 : 0;
}

}  // namespace pmbuild
