find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
add_executable(pmbuild pmbuild.cpp batch.cpp)
target_link_libraries(pmbuild PRIVATE gltf CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(pmbuild PRIVATE -Wall -Wextra)
# Batch mode records it with each output: a new version rebuilds what an older one made.
target_compile_definitions(pmbuild PRIVATE PM_VERSION="${PROJECT_VERSION}")
