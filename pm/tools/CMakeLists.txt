find_package(nlohmann_json REQUIRED)
# pmbuild's per-file build (build_file.cpp): pmbuild and the Python module (python/) share it, so
# both print and raise the same messages.
# Batch mode's rules (batch.cpp: which files, the manifest, skips, the summary) are in it too:
# python -m skelpm.batch plans and records with them.
add_library(pmbuild_core STATIC build_file.cpp batch.cpp)
target_include_directories(pmbuild_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pmbuild_core PUBLIC gltf PRIVATE nlohmann_json::nlohmann_json)
set_target_properties(pmbuild_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(pmbuild_core PRIVATE -Wall -Wextra)
# Batch mode records it with each output: a new version rebuilds what an older one made.
target_compile_definitions(pmbuild_core PRIVATE PM_VERSION="${PROJECT_VERSION}")
if(PM_BUILD_TOOLS)
  find_package(CLI11 REQUIRED)
  add_executable(pmbuild pmbuild.cpp)
  target_link_libraries(pmbuild PRIVATE pmbuild_core gltf CLI11::CLI11 nlohmann_json::nlohmann_json)
  target_compile_options(pmbuild PRIVATE -Wall -Wextra)
endif()
