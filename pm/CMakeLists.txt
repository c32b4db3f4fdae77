# skelpm's three libraries, each in its own folder with its public headers (include/pm) beside its
# sources (src), and the executables:
#   runtime  skelpm::runtime  what an engine links: the progressive mesh, its validation, the cursor,
#                             level selection, the split order, geomorphs, pose evaluation (STL + GLM)
#   builder  skelpm::builder  the multi-pose simplifier and the vsplit stream it records
#   gltf     skelpm::gltf     glTF input and the container's writer and reader (TinyGLTF, private)
#   tools    pmbuild, and pmbuild_core (its per-file build, which the Python module shares)
add_subdirectory(runtime)
add_subdirectory(builder)
add_subdirectory(gltf)
if(PM_BUILD_TOOLS OR PM_BUILD_PYTHON)
  add_subdirectory(tools)
endif()
