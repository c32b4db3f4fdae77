# libFuzzer targets (PM_FUZZ=ON, clang only). The whole tree is then built with
# -fsanitize=fuzzer-no-link,address,undefined (top-level CMakeLists.txt); each target links the
# fuzzer runtime. scripts/fuzz.sh builds them in build-fuzz/ and runs each for a bounded time.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PM_FUZZ needs clang (cmake -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang)")
endif()
foreach(target fuzz_import fuzz_container)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE pm)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
endforeach()
