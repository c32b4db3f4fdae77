#include "test_data.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <sys/wait.h>

namespace fs = std::filesystem;

namespace pm::test {
namespace {

std::string require_file(const std::string& path, const std::string& hint) {
  if (!fs::exists(path)) {
    ADD_FAILURE() << "missing test data: " << path << " (" << hint << ")";
    throw std::runtime_error("missing test data: " + path);
  }
  return path;
}

}  // namespace

std::string test_model(const std::string& name) {
  return require_file(std::string(PM_TEST_MODELS) + "/" + name, "tests/data/models is part of the repository: is the checkout complete?");
}

std::string asset(const std::string& name) {
  return require_file(std::string(PM_SOURCE_DIR) + "/assets/" + name, "generate it with scripts/make_hand.py");
}

std::string temp_path(const std::string& name) {
  fs::create_directories(PM_TEST_TMP);
  std::string path = std::string(PM_TEST_TMP) + "/" + name;
  fs::remove_all(path);
  return path;
}

int run_command(const std::string& command, std::string* output) {
  std::string full = command + " 2>&1";
  FILE* pipe = popen(full.c_str(), "r");
  if (!pipe) return -1;
  std::array<char, 4096> buffer{};
  std::string text;
  while (fgets(buffer.data(), buffer.size(), pipe)) text += buffer.data();
  int status = pclose(pipe);
  if (output) *output = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string assimp_file(const std::string& rel) {
  return require_file(std::string(PM_ASSIMP_MODELS) + "/" + rel, "install Debian assimp-testmodels (scripts/setup.sh)");
}

std::string assimp_model(const std::string& rel) {
  std::string src = require_file(std::string(PM_ASSIMP_MODELS) + "/" + rel, "install Debian assimp-testmodels (scripts/setup.sh)");
  fs::create_directories(std::string(PM_TEST_TMP) + "/assimp");
  std::string out = std::string(PM_TEST_TMP) + "/assimp/" + fs::path(rel).stem().string() + ".glb";
  if (!fs::exists(out)) {
    std::string log;
    int rc = run_command("assimp export '" + src + "' '" + out + "' -fglb2", &log);
    if (rc != 0 || !fs::exists(out)) {
      ADD_FAILURE() << "assimp export failed for " << src << " (install assimp-utils): " << log;
      throw std::runtime_error("assimp export failed: " + src);
    }
  }
  return out;
}

}  // namespace pm::test
