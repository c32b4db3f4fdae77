#include "pmeval_gate.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <tuple>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pm/error.h"

namespace pm::eval {
namespace {

// (model, fraction in percent, "animated" | "random") -> mean RMS/B, per method.
using CellKey = std::tuple<std::string, long, std::string>;
using Cells = std::map<CellKey, std::map<std::string, double>>;

Cells read_cells(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Failure(path + ": cannot be read");
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("models") || !j["models"].is_array())
    throw Failure(path + ": not pmeval --compare JSON (no \"models\" array)");
  Cells cells;
  for (const nlohmann::json& m : j["models"]) {
    if (!m.is_object() || !m.contains("model") || !m.contains("results") || !m["results"].is_array())
      throw Failure(path + ": a model without \"model\" or \"results\"");
    const std::string model = m["model"].get<std::string>();
    for (const nlohmann::json& r : m["results"]) {
      const std::string method = r.value("method", "");
      const long percent = std::lround(100.0 * r.value("fraction", 0.0));
      for (const char* kind : {"frames", "random"}) {
        if (!r.contains(kind) || !r[kind].contains("mean")) continue;
        const nlohmann::json& v = r[kind]["mean"]["rms"];
        // inf is written as null (a method that failed): never better than anything.
        const double rms = v.is_number() ? v.get<double>() : std::numeric_limits<double>::infinity();
        cells[{model, percent, std::string(kind) == "frames" ? "animated" : "random"}][method] = rms;
      }
    }
  }
  return cells;
}

double ratio(double now, double ref) {
  if (now == ref) return 1.0;  // both zero (a fraction nothing was taken from) or identical
  return ref > 0.0 ? now / ref : std::numeric_limits<double>::infinity();
}

// Whether skelpm has the lowest error of the cell's methods (strictly below every other).
bool first(const std::map<std::string, double>& methods) {
  const auto ours = methods.find("skelpm");
  if (ours == methods.end()) return false;
  for (const auto& [name, v] : methods)
    if (name != "skelpm" && !(ours->second < v)) return false;
  return true;
}

std::string cell_name(const CellKey& k) {
  return std::get<0>(k) + " " + std::to_string(std::get<1>(k)) + "% " + std::get<2>(k);
}

}  // namespace

int run_gate(const std::string& reference_path, const std::string& new_path, const GateLimits& limits) {
  const Cells ref = read_cells(reference_path), now = read_cells(new_path);
  std::vector<std::string> failures;
  double log_sum = 0.0;
  std::size_t n = 0, led = 0;
  std::map<std::string, std::pair<double, std::size_t>> per_model;  // log sum, count
  CellKey worst_cell;
  double worst = -1.0;
  for (const auto& [key, methods] : ref) {
    const auto r = methods.find("skelpm");
    if (r == methods.end()) continue;
    const auto cell = now.find(key);
    if (cell == now.end() || !cell->second.count("skelpm"))
      throw Failure(new_path + ": no skelpm figure for " + cell_name(key) + " (run pmeval --compare on the same corpus)");
    const double x = ratio(cell->second.at("skelpm"), r->second);
    log_sum += std::log(x);
    ++n;
    auto& pm = per_model[std::get<0>(key)];
    pm.first += std::log(x);
    ++pm.second;
    if (x > worst) worst = x, worst_cell = key;
    if (x > limits.per_cell) {
      char t[160];
      std::snprintf(t, sizeof t, "cell %s: %.4f > %.2f", cell_name(key).c_str(), x, limits.per_cell);
      failures.push_back(t);
    }
    if (first(methods)) {
      ++led;
      std::map<std::string, double> mixed = methods;  // NEW's rows where it has them
      for (const auto& [name, v] : cell->second) mixed[name] = v;
      if (!first(mixed)) failures.push_back("cell " + cell_name(key) + ": skelpm led in the reference and no longer does");
    }
  }
  if (n == 0) throw Failure(reference_path + ": no skelpm cells");
  const double overall = std::exp(log_sum / double(n));
  std::string worst_model;
  double worst_model_mean = -1.0;
  for (const auto& [model, s] : per_model) {
    const double g = std::exp(s.first / double(s.second));
    if (g > worst_model_mean) worst_model_mean = g, worst_model = model;
    if (g > limits.per_model) {
      char t[160];
      std::snprintf(t, sizeof t, "model %s: geometric mean %.4f > %.2f", model.c_str(), g, limits.per_model);
      failures.push_back(t);
    }
  }
  if (overall > limits.overall) {
    char t[160];
    std::snprintf(t, sizeof t, "all cells: geometric mean %.4f > %.2f", overall, limits.overall);
    failures.insert(failures.begin(), t);
  }
  std::printf("pmeval: gate: %zu cells over %zu models; geometric mean new/reference %.4f (limit %.2f); worst model %s "
              "%.4f (limit %.2f); worst cell %s %.4f (limit %.2f); skelpm first in %zu cells of the reference\n",
              n, per_model.size(), overall, limits.overall, worst_model.c_str(), worst_model_mean, limits.per_model,
              cell_name(worst_cell).c_str(), worst, limits.per_cell, led);
  for (const std::string& f : failures) std::printf("pmeval: gate: FAIL %s\n", f.c_str());
  std::printf("pmeval: gate: %s\n", failures.empty() ? "pass" : "fail");
  return failures.empty() ? 0 : 1;
}

}  // namespace pm::eval
