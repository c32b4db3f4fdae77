# Evaluation: the paper's error metric over animated poses, and the baselines users would pick.
find_package(meshoptimizer REQUIRED)
# Only the baselines use OpenMesh; the library does not.
find_package(OpenMesh REQUIRED)
find_package(nlohmann_json REQUIRED)
add_library(pm_eval
  evaluate.cpp
  metric.cpp
  posing.cpp
  baselines.cpp
  quality.cpp
  plot.cpp
  whole_model.cpp
)
# Debian's libstb-dev puts the single-header libraries under include/stb/.
find_path(PM_STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb REQUIRED)
target_include_directories(pm_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${PM_STB_INCLUDE_DIR})
target_link_libraries(pm_eval PUBLIC gltf nlohmann_json::nlohmann_json PRIVATE meshoptimizer::meshoptimizer OpenMeshCore OpenMeshTools)
target_compile_options(pm_eval PRIVATE -Wall -Wextra)
# The Python module links it into a shared object.
set_target_properties(pm_eval PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_definitions(pm_eval PRIVATE _USE_MATH_DEFINES)

if(PM_BUILD_TOOLS)
  find_package(CLI11 REQUIRED)
  find_package(nlohmann_json REQUIRED)
  add_executable(pmeval pmeval.cpp pmeval_compare.cpp pmeval_gate.cpp)
  target_link_libraries(pmeval PRIVATE pm_eval CLI11::CLI11 nlohmann_json::nlohmann_json)
  target_compile_options(pmeval PRIVATE -Wall -Wextra)
endif()
