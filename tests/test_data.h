// Locating real test models. Every function fails the calling test loudly (and throws) when the
// data is missing: a test never silently skips.
#pragma once
#include <string>

namespace pm::test {

// tests/data/models/NAME: third-party models committed with their origin and licence (SOURCES.md).
std::string test_model(const std::string& name);
// assets/NAME in the repository.
std::string asset(const std::string& name);
// /usr/share/assimp/models/REL (Debian assimp-testmodels) converted to .glb once per run with
// `assimp export` (Debian assimp-utils); returns the converted file.
std::string assimp_model(const std::string& rel);
// /usr/share/assimp/models/REL as shipped (for files already in glTF).
std::string assimp_file(const std::string& rel);
// A fresh path under the test build's temporary folder (the folder exists, the file does not).
std::string temp_path(const std::string& name);
// Runs a shell command, returns its exit status; stdout+stderr go to *output when given.
int run_command(const std::string& command, std::string* output = nullptr);

}  // namespace pm::test
