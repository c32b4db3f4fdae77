find_package(GTest REQUIRED)
include(GoogleTest)

# Real models: tests/data/models (committed, with SOURCES.md) and Debian assimp-testmodels.
set(PM_TEST_MODELS "${PROJECT_SOURCE_DIR}/tests/data/models")
set(PM_ASSIMP_MODELS /usr/share/assimp/models)

add_executable(pm_tests
  test_main.cpp
  test_data.cpp
  import_test.cpp
  attributes_test.cpp
  skeleton_test.cpp
  build_test.cpp
  container_test.cpp
  lod_state_test.cpp
  runtime_test.cpp
  split_order_test.cpp
  quality_test.cpp
  cli_test.cpp
  pmeval_test.cpp
  eval_test.cpp
  bad_input_test.cpp
  compressed_input_test.cpp
  parts_test.cpp
  references_test.cpp
  scenes_test.cpp
  stream_test.cpp
  scene_head_test.cpp
  queue_structures_test.cpp
  pose_store_test.cpp
  rigid_quadrics_test.cpp
)
find_package(nlohmann_json REQUIRED)
target_link_libraries(pm_tests PRIVATE gltf pm_eval GTest::gtest nlohmann_json::nlohmann_json)
target_compile_options(pm_tests PRIVATE -Wall -Wextra)
target_compile_definitions(pm_tests PRIVATE
  PM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PM_TEST_MODELS="${PM_TEST_MODELS}"
  PM_ASSIMP_MODELS="${PM_ASSIMP_MODELS}"
  PM_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  PM_PMBUILD="$<TARGET_FILE:pmbuild>")
target_compile_definitions(pm_tests PRIVATE PM_PMEVAL="$<TARGET_FILE:pmeval>")
if(PM_BUILD_VIEWER)
  # The catalogue also runs through pmview --headless (the viewer is added after tests/).
  target_compile_definitions(pm_tests PRIVATE PM_PMVIEW="$<TARGET_FILE:pmview>")
  add_dependencies(pm_tests pmview)
endif()
add_dependencies(pm_tests pmbuild pmeval)
if(PM_BUILD_BENCH)
  # The quality gate's corpus has a subdivided character (scripts/gate.sh).
  target_compile_definitions(pm_tests PRIVATE PM_SUBDIVIDE="$<TARGET_FILE:pm_subdivide>")
  add_dependencies(pm_tests pm_subdivide)
endif()
gtest_discover_tests(pm_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)

# The installed package and a consumer built against it (tests/consumer).
if(PM_INSTALL AND PM_BUILD_TOOLS)
  add_test(NAME package_consumer COMMAND ${CMAKE_COMMAND}
    -DPM_BUILD_DIR=${PROJECT_BINARY_DIR} -DPM_SOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/tmp/package -DMODEL=${PROJECT_SOURCE_DIR}/assets/hand.glb
    -DMULTI_PART_MODEL=${PROJECT_SOURCE_DIR}/assets/robot.glb
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/check_package.cmake)
  set_tests_properties(package_consumer PROPERTIES LABELS package TIMEOUT 900)
endif()
