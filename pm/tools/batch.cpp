// pmbuild's batch mode (see batch.h).
#include "batch.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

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

// out_dir/pmbuild-manifest.json: output file name -> {input, options} of its last build.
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

bool up_to_date(const BatchJob& job, const nlohmann::json& manifest, const std::string& signature) {
  const std::string name = fs::path(job.output).filename().string();
  auto it = manifest.find(name);
  if (it == manifest.end() || !it->is_object() || it->value("options", "") != signature ||
      it->value("input", "") != job.input)
    return false;
  std::error_code e1, e2;
  const auto out_time = fs::last_write_time(job.output, e1), in_time = fs::last_write_time(job.input, e2);
  return !e1 && !e2 && out_time > in_time;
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

int run_batch(std::vector<BatchJob> jobs, const std::string& out_dir, const BatchOptions& options,
              const std::function<int(const BatchJob&, std::ostream&)>& build) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (!fs::is_directory(out_dir)) {
    std::cerr << "pmbuild: cannot create the output folder " << out_dir << (ec ? ": " + ec.message() : "") << "\n";
    return 1;
  }
  nlohmann::json manifest = read_manifest(out_dir);
  std::vector<std::string> messages(jobs.size());
  enum class Outcome : uint8_t { kBuilt, kSkipped, kFailed };
  std::vector<Outcome> outcome(jobs.size(), Outcome::kFailed);
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (!jobs[i].error.empty())
      messages[i] = jobs[i].error;
    else if (!options.force && up_to_date(jobs[i], manifest, options.signature))
      outcome[i] = Outcome::kSkipped;
    else
      todo.push_back(i);
  }

  const bool bar = !options.quiet && isatty(fileno(stderr));
  std::mutex mutex;  // guards the bar's counts
  std::size_t done = jobs.size() - todo.size(), failed = 0;
  for (std::size_t i = 0; i < jobs.size(); ++i) failed += outcome[i] == Outcome::kFailed && !messages[i].empty();
  if (bar) draw_bar(done, jobs.size(), failed);
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t k; (k = next.fetch_add(1)) < todo.size();) {
      const std::size_t i = todo[k];
      std::ostringstream err;
      int status = 1;
      try {
        status = build(jobs[i], err);
      } catch (const std::exception& e) {
        err << "pmbuild: " << e.what() << "\n";
      }
      std::lock_guard<std::mutex> lock(mutex);
      outcome[i] = status == 0 ? Outcome::kBuilt : Outcome::kFailed;
      messages[i] = err.str();
      if (status != 0 && messages[i].empty()) messages[i] = "failed with no message";
      ++done;
      failed += status != 0;
      if (bar) draw_bar(done, jobs.size(), failed);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min<int>(options.parallel, int(todo.size())); ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  if (bar) std::fprintf(stderr, "\r\033[K");

  std::size_t built = 0, skipped = 0;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const std::string name = fs::path(jobs[i].output).filename().string();
    if (outcome[i] == Outcome::kBuilt) {
      ++built;
      manifest[name] = {{"input", jobs[i].input}, {"options", options.signature}};
    } else if (outcome[i] == Outcome::kSkipped) {
      ++skipped;
    } else {
      manifest.erase(name);
    }
  }
  if (!write_manifest(out_dir, manifest))
    std::cerr << "pmbuild: cannot write " << (fs::path(out_dir) / kManifest).string()
              << " (the next run rebuilds every file)\n";
  std::size_t failures = jobs.size() - built - skipped;
  if (!options.quiet)
    std::printf("pmbuild: %zu file(s): %zu built, %zu up to date, %zu failed\n", jobs.size(), built, skipped, failures);
  if (failures) {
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
  return failures ? 1 : 0;
}

}  // namespace pmbuild
