cmake_minimum_required(VERSION 3.20)
project(skelpm VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

# Tools, tests and benchmarks are for the top-level project; a parent project gets the library.
set(_pm_top OFF)
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(_pm_top ON)
endif()
option(PM_BUILD_TOOLS "Build pmbuild and pmeval" ${_pm_top})
option(PM_BUILD_TESTS "Build the tests" ${_pm_top})
option(PM_BUILD_BENCH "Build the benchmarks" ${_pm_top})
option(PM_BUILD_VIEWER "Build pmview (GLFW, OSMesa, Dear ImGui)" ${_pm_top})
option(PM_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(PM_FUZZ "Build the libFuzzer targets (tests/fuzz; needs clang)" OFF)
option(PM_BUILD_PYTHON "Build the Python module skelpm._skelpm (python/; pip install . builds it alone)" OFF)
option(PM_INSTALL "Install rules for the library, headers, tools and the skelpm CMake package" ${_pm_top})

if(PM_SANITIZE)
  # float-cast-overflow: GCC's "undefined" leaves it out (clang's has it); an out-of-range
  # float -> int conversion is what fuzz_import found (tests/data/odd/odd_weights_sum_zero_far.glb).
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()
if(PM_FUZZ)
  # Coverage for libFuzzer plus the sanitizers, on everything the fuzz targets link.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(glm REQUIRED)
find_package(TinyGLTF REQUIRED)
# Compressed input (KHR_draco_mesh_compression, EXT_meshopt_compression) is decoded on import.
find_package(draco REQUIRED)
find_package(meshoptimizer REQUIRED)

add_subdirectory(pm)
# The evaluation library serves the tools, tests, benchmarks and the Python module only.
if(PM_BUILD_TOOLS OR PM_BUILD_TESTS OR PM_BUILD_BENCH OR PM_BUILD_PYTHON)
  add_subdirectory(eval)
endif()
if(PM_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(PM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(PM_BUILD_VIEWER)
  add_subdirectory(viewer)
endif()
if(PM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# The package: find_package(skelpm CONFIG) gives skelpm::runtime (STL + GLM), skelpm::builder (the
# simplifier; STL + GLM) and skelpm::gltf (the importer and the container writer and reader). The
# libraries are static by default (BUILD_SHARED_LIBS=ON makes them shared); a static gltf library's
# private dependencies (TinyGLTF, draco, meshoptimizer) must be linked by the consumer too, so
# skelpmConfig.cmake finds them, but only when the gltf component is asked for:
# find_package(skelpm COMPONENTS runtime) needs GLM alone.
if(PM_INSTALL)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  set(_pm_dest ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(TARGETS runtime EXPORT skelpmRuntimeTargets ${_pm_dest})
  install(TARGETS builder EXPORT skelpmBuilderTargets ${_pm_dest})
  install(TARGETS gltf EXPORT skelpmGltfTargets ${_pm_dest})
  foreach(_lib runtime builder gltf)
    install(DIRECTORY pm/${_lib}/include/pm DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
  endforeach()
  if(PM_BUILD_TOOLS)
    install(TARGETS pmbuild pmeval RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
  set(_pm_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/skelpm)
  foreach(_export Runtime Builder Gltf)
    install(EXPORT skelpm${_export}Targets NAMESPACE skelpm:: DESTINATION ${_pm_cmake_dir})
  endforeach()
  configure_package_config_file(cmake/skelpmConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/skelpmConfig.cmake
    INSTALL_DESTINATION ${_pm_cmake_dir})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/skelpmConfigVersion.cmake
    COMPATIBILITY SameMajorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/skelpmConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/skelpmConfigVersion.cmake
    DESTINATION ${_pm_cmake_dir})
endif()
