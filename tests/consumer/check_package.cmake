# ctest driver: installs the build tree into a fresh prefix, builds tests/consumer against it
# (find_package(skelpm CONFIG)) and runs it, then configures the consumer with skelpm as a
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
foreach(f include/pm/build.h include/pm/lod_state.h include/pm/container.h bin/pmbuild bin/pmeval
          lib/cmake/skelpm/skelpmConfig.cmake lib/cmake/skelpm/skelpmConfigVersion.cmake
          lib/cmake/skelpm/skelpmTargets.cmake)
  if(NOT EXISTS "${prefix}/${f}")
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
file(GLOB internal "${prefix}/include/pm/*internal*" "${prefix}/include/pm/source_document.h")
if(internal)
  message(FATAL_ERROR "internal headers installed: ${internal}")
endif()

run(${CMAKE_COMMAND} -S "${PM_SOURCE_DIR}/tests/consumer" -B "${WORK_DIR}/installed" -G Ninja
    "-DCMAKE_PREFIX_PATH=${prefix}" -DCMAKE_BUILD_TYPE=Release)
run(${CMAKE_COMMAND} --build "${WORK_DIR}/installed")
run("${WORK_DIR}/installed/consumer" "${MODEL}")
run("${prefix}/bin/pmbuild" --help)

run(${CMAKE_COMMAND} -S "${PM_SOURCE_DIR}/tests/consumer" -B "${WORK_DIR}/subproject" -G Ninja
    "-DSKELPM_SOURCE_DIR=${PM_SOURCE_DIR}")
