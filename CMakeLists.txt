cmake_minimum_required(VERSION 3.22)
project(formation VERSION 0.1.0 DESCRIPTION "Deterministic MADDPG formation control for P3DX robots"
        LANGUAGES CXX)

# ---- options ---------------------------------------------------------------------------------
option(FORMATION_BUILD_TESTS "Build the GoogleTest suite" ON)
option(FORMATION_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(FORMATION_BUILD_FUZZ "Build the libFuzzer targets (clang++: the fuzz preset)" OFF)
option(FORMATION_WARNINGS_AS_ERRORS "Turn compiler warnings into errors (CI)" OFF)
set(FORMATION_BUILD_ROS_NODE "AUTO" CACHE STRING "Build the ROS 1 deploy node: ON, OFF or AUTO")
set(FORMATION_BUILD_MPI "AUTO" CACHE STRING "Spread formation sweep over MPI ranks: ON, OFF or AUTO")
set(FORMATION_BUILD_PYTHON "AUTO" CACHE STRING "Build the Python module (pybind11): ON, OFF or AUTO")
# Bit-equality is promised per build; the instruction set is a build option recorded in every
# binary and checkpoint. The default is the x86-64 baseline (SSE2) so that every machine of a
# heterogeneous cluster computes the same bits.
set(FORMATION_ISA "x86-64" CACHE STRING "Value of -march (x86-64, x86-64-v2, x86-64-v3, native)")
option(FORMATION_DEBUG_NAN_FILL "Fill freshly allocated workspaces with NaN" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(FormationTargets)
include(GNUInstallDirs)

# ---- dependencies (Debian packages) --------------------------------------------------------------
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(cereal REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(tomlplusplus 3.3 REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(Threads REQUIRED)
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)
find_path(XXHASH_INCLUDE_DIR xxhash.h REQUIRED)

add_subdirectory(lib)
add_subdirectory(envs)
add_subdirectory(deploy)
add_subdirectory(trainer)

# ---- layering: what each library must not link (checked once every target exists) --------------
formation_forbid_link(formation::envs "the environment does not link the learner"
                      formation::lib)
formation_forbid_link(formation::envs_model "the robot-side model links formation::core only"
                      formation::par formation::lib TBB::tbb OpenMP::OpenMP_CXX)
formation_forbid_link(formation::deploy "the robots run no learner, TBB or OpenMP"
                      formation::envs formation::par formation::lib TBB::tbb OpenMP::OpenMP_CXX)

if(FORMATION_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)  # with tests/fuzz
elseif(FORMATION_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
# After enable_testing(): the module's pytest suite is a ctest test (label python).
add_subdirectory(python)
if(FORMATION_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# ---- install and package config ----------------------------------------------------------------
include(CMakePackageConfigHelpers)
install(EXPORT formationTargets NAMESPACE formation:: FILE formationTargets.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/formation)
configure_package_config_file(cmake/formationConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/formationConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/formation)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/formationConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/formationConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/formationConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/formation)
