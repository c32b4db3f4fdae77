# ctest driver: installs the build tree into a fresh prefix, builds tests/consumer against it
# (find_package(skelpm CONFIG)) and runs it; builds examples/engine_runtime (an engine with its
# own glTF loader, skelpm::runtime only) against it with TinyGLTF hidden from CMake and runs it on
# a container the installed pmbuild writes; then configures the consumer with skelpm as a
# subproject (no tools, tests or benchmarks may appear there).
# cmake -DPM_BUILD_DIR=... -DPM_SOURCE_DIR=... -DWORK_DIR=... -DMODEL=... -P check_package.cmake
foreach(v PM_BUILD_DIR PM_SOURCE_DIR WORK_DIR MODEL)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "${v} not set")
  endif()
endforeach()

function(run)
  execute_process(COMMAND ${ARGV} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGV}\n${out}")
  endif()
  message(STATUS "ok: ${ARGV}")
endfunction()

file(REMOVE_RECURSE "${WORK_DIR}")
set(prefix "${WORK_DIR}/prefix")
run(${CMAKE_COMMAND} --install "${PM_BUILD_DIR}" --prefix "${prefix}")
foreach(f include/pm/build.h include/pm/lod_state.h include/pm/container.h include/pm/split_order.h bin/pmbuild
          bin/pmeval lib/cmake/skelpm/skelpmConfig.cmake lib/cmake/skelpm/skelpmConfigVersion.cmake
          lib/cmake/skelpm/skelpmRuntimeTargets.cmake lib/cmake/skelpm/skelpmBuilderTargets.cmake
          lib/cmake/skelpm/skelpmGltfTargets.cmake)
  if(NOT EXISTS "${prefix}/${f}")
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
file(GLOB internal "${prefix}/include/pm/*internal*" "${prefix}/include/pm/source_document.h")
if(internal)
  message(FATAL_ERROR "internal headers installed: ${internal}")
endif()

# The package asks consumers for no OpenMesh (only the evaluation's baselines use it), and the
# runtime for nothing but GLM.
file(GLOB package_files "${prefix}/lib/cmake/skelpm/*.cmake")
foreach(f ${package_files})
  file(READ "${f}" text)
  if(text MATCHES "OpenMesh")
    message(FATAL_ERROR "the installed package mentions OpenMesh: ${f}")
  endif()
endforeach()
foreach(lib Runtime Builder)
  file(READ "${prefix}/lib/cmake/skelpm/skelpm${lib}Targets.cmake" text)
  if(text MATCHES "TinyGLTF|tinygltf")
    message(FATAL_ERROR "skelpm's ${lib} library depends on TinyGLTF")
  endif()
endforeach()

run(${CMAKE_COMMAND} -S "${PM_SOURCE_DIR}/examples/engine_runtime" -B "${WORK_DIR}/engine" -G Ninja
    "-DCMAKE_PREFIX_PATH=${prefix}" -DCMAKE_BUILD_TYPE=Release -DCMAKE_DISABLE_FIND_PACKAGE_TinyGLTF=ON
    -DCMAKE_DISABLE_FIND_PACKAGE_OpenMesh=ON)
run(${CMAKE_COMMAND} --build "${WORK_DIR}/engine")
run("${prefix}/bin/pmbuild" -i "${MODEL}" -o "${WORK_DIR}/model.pm.glb" -q)
run("${WORK_DIR}/engine/engine_runtime" "${WORK_DIR}/model.pm.glb")
if(DEFINED MULTI_PART_MODEL)
  run("${prefix}/bin/pmbuild" -i "${MULTI_PART_MODEL}" -o "${WORK_DIR}/multi.pm.glb" -q)
  run("${WORK_DIR}/engine/engine_runtime" "${WORK_DIR}/multi.pm.glb")
endif()

run(${CMAKE_COMMAND} -S "${PM_SOURCE_DIR}/tests/consumer" -B "${WORK_DIR}/installed" -G Ninja
    "-DCMAKE_PREFIX_PATH=${prefix}" -DCMAKE_BUILD_TYPE=Release)
run(${CMAKE_COMMAND} --build "${WORK_DIR}/installed")
run("${WORK_DIR}/installed/consumer" "${MODEL}")
run("${prefix}/bin/pmbuild" --help)

run(${CMAKE_COMMAND} -S "${PM_SOURCE_DIR}/tests/consumer" -B "${WORK_DIR}/subproject" -G Ninja
    "-DSKELPM_SOURCE_DIR=${PM_SOURCE_DIR}")
