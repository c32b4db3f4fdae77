# libFuzzer targets (PM_FUZZ=ON, clang only). The whole tree is then built with
# -fsanitize=fuzzer-no-link,address,undefined (top-level CMakeLists.txt); each target links the
# fuzzer runtime. scripts/fuzz.sh builds them in build-fuzz/ and runs each for a bounded time.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PM_FUZZ needs clang (cmake -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang)")
endif()
add_executable(fuzz_import fuzz_import.cpp)
add_executable(fuzz_container fuzz_container.cpp)
# External URIs in a sandbox folder; looks into the loaded document (pm's internal header).
add_executable(fuzz_gltf_files fuzz_gltf_files.cpp)
target_include_directories(fuzz_gltf_files PRIVATE ${PROJECT_SOURCE_DIR}/pm/gltf/src)
target_link_libraries(fuzz_gltf_files PRIVATE TinyGLTF::TinyGLTF)
# pmview's load path: the viewer's model (no GL) compiled in.
add_executable(fuzz_view fuzz_view.cpp ${PROJECT_SOURCE_DIR}/viewer/view_model.cpp)
target_include_directories(fuzz_view PRIVATE ${PROJECT_SOURCE_DIR}/viewer)
# pmbuild's batch manifest reader: batch.cpp compiled in (the tools are not built here).
find_package(nlohmann_json REQUIRED)
add_executable(fuzz_manifest fuzz_manifest.cpp ${PROJECT_SOURCE_DIR}/pm/tools/batch.cpp)
target_include_directories(fuzz_manifest PRIVATE ${PROJECT_SOURCE_DIR}/pm/tools)
target_link_libraries(fuzz_manifest PRIVATE nlohmann_json::nlohmann_json)
# The streaming reader (format 3.0), runtime only.
add_executable(fuzz_stream fuzz_stream.cpp)
foreach(target fuzz_import fuzz_container fuzz_gltf_files fuzz_view fuzz_manifest fuzz_stream)
  target_link_libraries(${target} PRIVATE gltf)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
endforeach()
