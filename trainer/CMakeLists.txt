# formation::trainer: config, run directory, training loop, evaluation; `formation` the CLI.
file(GLOB FORMATION_TRAINER_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(formation_trainer STATIC ${FORMATION_TRAINER_SOURCES})
add_library(formation::trainer ALIAS formation_trainer)
formation_defaults(formation_trainer)
# GCC 12 reports false -Wrestrict positives on std::string concatenation (GCC bug 105329).
target_compile_options(formation_trainer PRIVATE -Wno-restrict)
target_include_directories(formation_trainer PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(formation_trainer PUBLIC formation::envs formation::lib CLI11::CLI11
                                        PRIVATE nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus)
# MPI (FORMATION_BUILD_MPI = AUTO | ON | OFF): under mpirun `formation sweep` spreads its seeds
# over the ranks and `formation train` spreads each update's gradient blocks over them. Only
# mpi_ranks.cpp calls MPI, and only when the process was started by mpirun.
formation_tristate(FORMATION_BUILD_MPI mpi_mode)
set(FORMATION_WITH_MPI 0)
if(NOT mpi_mode STREQUAL "OFF")
  # The C API through the CXX component (the project enables no C), without the deprecated
  # C++ bindings.
  set(MPI_CXX_SKIP_MPICXX ON)
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    set(FORMATION_WITH_MPI 1)
    target_link_libraries(formation_trainer PRIVATE MPI::MPI_CXX)
  elseif(mpi_mode STREQUAL "ON")
    message(FATAL_ERROR "FORMATION_BUILD_MPI=ON but MPI was not found (apt-get install "
                        "libopenmpi-dev openmpi-bin, or run tools/setup.sh)")
  else()
    message(STATUS "formation sweep: no MPI found, one process only (tools/setup.sh installs it)")
  endif()
endif()
set(FORMATION_WITH_MPI ${FORMATION_WITH_MPI} PARENT_SCOPE)
target_compile_definitions(formation_trainer PRIVATE FORMATION_WITH_MPI=${FORMATION_WITH_MPI})

# Where `formation train` finds tools/plot_run.py for the learning curve.
target_compile_definitions(formation_trainer PRIVATE
  FORMATION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(formation main.cpp)
formation_defaults(formation)
target_link_libraries(formation PRIVATE formation::trainer)
install(TARGETS formation RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
