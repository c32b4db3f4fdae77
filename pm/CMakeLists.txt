# skelpm's three libraries, each in its own folder with its public headers (include/pm) beside its
# sources (src), and the executables:
#   runtime  skelpm::runtime  what an engine links: the progressive mesh, its validation, the cursor,
#                             level selection, the split order, geomorphs, pose evaluation (STL + GLM)
#   builder  skelpm::builder  the multi-pose simplifier and the vsplit stream it records
#   gltf     skelpm::gltf     glTF input and the container's writer and reader (TinyGLTF, private)
#   tools    pmbuild, and pmbuild_core (its per-file build and batch rules, which the Python module shares)

# A skelpm library `name` from its sources: skelpm::name, libskelpm_name, its include/ public,
# position independent (the Python module links it), warnings on.
function(skelpm_library name)
  add_library(${name} ${ARGN})
  add_library(skelpm::${name} ALIAS ${name})
  set_target_properties(${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME skelpm_${name} POSITION_INDEPENDENT_CODE ON)
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:include>)
  target_compile_options(${name} PRIVATE -Wall -Wextra)
endfunction()

add_subdirectory(runtime)
add_subdirectory(builder)
add_subdirectory(gltf)
if(PM_BUILD_TOOLS OR PM_BUILD_PYTHON)
  add_subdirectory(tools)
endif()
