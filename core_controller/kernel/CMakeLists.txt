cmake_minimum_required(VERSION 3.18)
project(wbos_kernel LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Python 3.11 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "import nanobind, sysconfig; print(nanobind.cmake_dir()); print(sysconfig.get_paths()['purelib'])"
  OUTPUT_VARIABLE python_paths OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
string(REPLACE "\n" ";" python_paths "${python_paths}")
list(GET python_paths 0 nanobind_ROOT)
list(GET python_paths 1 site_packages)
# The pin wheel's C++ Pinocchio and its dependencies (Eigen, Boost, urdfdom, coal) live in cmeel.prefix.
list(PREPEND CMAKE_PREFIX_PATH "${site_packages}/cmeel.prefix")
find_package(nanobind CONFIG REQUIRED)
find_package(pinocchio REQUIRED)

# NOMINSIZE: nanobind builds for size (-Os) by default, which makes the Eigen code several times slower.
# The longest compiles first, so that the build starts them first (docs/design.md §1).
nanobind_add_module(wbos_kernel NB_STATIC NOMINSIZE
  src/inverse_inertia.cpp src/model.cpp src/stages.cpp src/poses.cpp src/controller.cpp src/module.cpp)
target_link_libraries(wbos_kernel PRIVATE pinocchio::pinocchio)
# Installed into site-packages beside cmeel.prefix: find Pinocchio's libraries there at run time.
set_target_properties(wbos_kernel PROPERTIES INSTALL_RPATH "$ORIGIN/cmeel.prefix/lib")
install(TARGETS wbos_kernel LIBRARY DESTINATION .)
