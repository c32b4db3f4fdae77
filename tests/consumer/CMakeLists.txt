# A downstream project using skelpm the two ways the ecosystem expects:
#   installed:   cmake -S tests/consumer -B b -DCMAKE_PREFIX_PATH=<prefix>   (find_package)
#   subproject:  cmake -S tests/consumer -B b -DSKELPM_SOURCE_DIR=<checkout> (add_subdirectory)
# tests/consumer/check_package.cmake drives both from ctest.
cmake_minimum_required(VERSION 3.20)
project(skelpm_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

if(SKELPM_SOURCE_DIR)
  add_subdirectory(${SKELPM_SOURCE_DIR} skelpm)
  # Only the library is built for a parent project.
  foreach(t pmbuild pmeval pm_tests pm_bench pm_eval pmview)
    if(TARGET ${t})
      message(FATAL_ERROR "skelpm as a subproject defines ${t}: tools, tests and benchmarks must default off")
    endif()
  endforeach()
  if(NOT TARGET skelpm::gltf)
    message(FATAL_ERROR "skelpm as a subproject gives no skelpm::gltf")
  endif()
else()
  find_package(skelpm 0.1 CONFIG REQUIRED)
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE skelpm::gltf)
