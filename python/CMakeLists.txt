# skelpm._skelpm, the Python module's C++ side (pip install . builds it alone; pyproject.toml).
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)
pybind11_add_module(_skelpm MODULE src/bindings.cpp)
target_link_libraries(_skelpm PRIVATE pmbuild_core pm_eval gltf)
target_compile_options(_skelpm PRIVATE -Wall -Wextra)
# scikit-build-core installs into the wheel's root; the package's folder is skelpm/.
install(TARGETS _skelpm LIBRARY DESTINATION skelpm)
