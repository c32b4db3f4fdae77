# An engine that has its own glTF loader and links only skelpm's runtime (STL + GLM, no tinygltf):
#   cmake -S examples/engine_runtime -B b -DCMAKE_PREFIX_PATH=<skelpm prefix> && cmake --build b
#   b/engine_runtime model.pm.glb
# tests/consumer/check_package.cmake builds and runs it against the installed package (ctest).
cmake_minimum_required(VERSION 3.20)
project(engine_runtime LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(skelpm 0.1 CONFIG REQUIRED COMPONENTS runtime)
# The engine's own JSON parser for its glTF loader (any would do).
find_package(nlohmann_json REQUIRED)

add_executable(engine_runtime main.cpp)
target_link_libraries(engine_runtime PRIVATE skelpm::runtime nlohmann_json::nlohmann_json)
target_compile_options(engine_runtime PRIVATE -Wall -Wextra)
