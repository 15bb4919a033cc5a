# Unit tests of the trainer library, and end-to-end tests that run the real `formation` binary
# (its path is passed as FORMATION_BIN).
formation_test(trainer_test_config SOURCES test_config.cpp LIBS formation::trainer LABELS trainer
               TIMEOUT 60)
formation_test(trainer_test_schema_walk SOURCES test_schema_walk.cpp LIBS formation::trainer
               LABELS trainer TIMEOUT 60)
formation_test(trainer_test_seed_list SOURCES test_seed_list.cpp LIBS formation::trainer
               LABELS trainer TIMEOUT 60)
formation_test(trainer_test_cli_parser SOURCES test_cli_parser.cpp LIBS formation::trainer
               LABELS trainer TIMEOUT 60)
# A checkpoint of an earlier build re-saves to the same bytes (tests/data/README.md).
formation_test(trainer_test_checkpoint_compat SOURCES test_checkpoint_compat.cpp
               LIBS formation::trainer LABELS trainer TIMEOUT 60)
target_compile_definitions(trainer_test_checkpoint_compat PRIVATE
                           FORMATION_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/../data")
foreach(name cli resume determinism eval sweep json_keys kernel_isa)
  formation_test(trainer_test_${name} SOURCES test_${name}.cpp
                 LIBS formation::trainer nlohmann_json::nlohmann_json LABELS trainer TIMEOUT 300)
  set_property(TEST trainer_test_${name} APPEND PROPERTY ENVIRONMENT
               "FORMATION_BIN=$<TARGET_FILE:formation>")
  add_dependencies(trainer_test_${name} formation)
endforeach()
set_property(TEST trainer_test_resume APPEND PROPERTY LABELS slow)
# The divergence guard: forced through a checkpoint the test patches (tests/io/checkpoint_bytes.h).
formation_test(trainer_test_divergence SOURCES test_divergence.cpp LIBS formation::trainer
               LABELS trainer TIMEOUT 300)
target_include_directories(trainer_test_divergence PRIVATE ${XXHASH_INCLUDE_DIR})
set_property(TEST trainer_test_divergence APPEND PROPERTY ENVIRONMENT
             "FORMATION_BIN=$<TARGET_FILE:formation>")
add_dependencies(trainer_test_divergence formation)

# formation sweep and train under a real mpirun (Debian's Open MPI), when the build has MPI.
if(FORMATION_WITH_MPI)
  formation_test(trainer_test_sweep_mpi SOURCES test_sweep_mpi.cpp LIBS formation::trainer
                 LABELS "trainer;mpi" TIMEOUT 300)
  set_property(TEST trainer_test_sweep_mpi APPEND PROPERTY ENVIRONMENT
               "FORMATION_BIN=$<TARGET_FILE:formation>" "FORMATION_MPIEXEC=${MPIEXEC_EXECUTABLE}")
  add_dependencies(trainer_test_sweep_mpi formation)
  # formation train with each update spread over the ranks.
  formation_test(trainer_test_train_mpi SOURCES test_train_mpi.cpp LIBS formation::trainer
                 LABELS "trainer;mpi" TIMEOUT 300)
  set_property(TEST trainer_test_train_mpi APPEND PROPERTY ENVIRONMENT
               "FORMATION_BIN=$<TARGET_FILE:formation>" "FORMATION_MPIEXEC=${MPIEXEC_EXECUTABLE}")
  add_dependencies(trainer_test_train_mpi formation)
  # The sweep as a Slurm job on a one-node cluster the test starts itself (exit 77: skipped,
  # with the reason printed, when slurm-wlm/munge are missing or not root).
  add_test(NAME trainer_test_sweep_slurm
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/test_sweep_slurm.sh)
  set_tests_properties(trainer_test_sweep_slurm PROPERTIES LABELS "trainer;mpi;slurm" TIMEOUT 600
                       SKIP_RETURN_CODE 77
                       ENVIRONMENT "FORMATION_BIN=$<TARGET_FILE:formation>;SOURCE_DIR=${PROJECT_SOURCE_DIR}")
else()
  message(STATUS "trainer_test_sweep_mpi, trainer_test_train_mpi: not built (no MPI; tools/setup.sh installs it)")
endif()

# Injected I/O faults: an LD_PRELOAD shim (io_fault_shim.c) fails write, fsync or rename on chosen
# files during a real run. Interposing libc calls is a Linux + glibc arrangement; elsewhere the
# test is not built. A sanitizer runtime must load first, so the asan build leaves it out too.
include(CheckSymbolExists)
check_symbol_exists(gnu_get_libc_version "gnu/libc-version.h" FORMATION_HAVE_GLIBC)
if(CMAKE_SYSTEM_NAME STREQUAL "Linux" AND FORMATION_HAVE_GLIBC
   AND NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  enable_language(C)
  add_library(trainer_io_fault_shim MODULE io_fault_shim.c)
  target_link_libraries(trainer_io_fault_shim PRIVATE ${CMAKE_DL_LIBS})
  formation_test(trainer_test_io_faults SOURCES test_io_faults.cpp LIBS formation::trainer
                 LABELS trainer TIMEOUT 300)
  set_property(TEST trainer_test_io_faults APPEND PROPERTY ENVIRONMENT
               "FORMATION_BIN=$<TARGET_FILE:formation>"
               "FORMATION_IO_FAULT_SHIM=$<TARGET_FILE:trainer_io_fault_shim>")
  add_dependencies(trainer_test_io_faults formation trainer_io_fault_shim)
  # SIGKILL at 20 moments drawn from a printed seed: a train run (the shim stops it inside a
  # checkpoint's, actor.bin's or metrics.jsonl's write for 9 of them) and a sweep under mpirun.
  formation_test(trainer_test_sigkill SOURCES test_sigkill.cpp LIBS formation::trainer
                 LABELS trainer TIMEOUT 600)
  set_property(TEST trainer_test_sigkill APPEND PROPERTY ENVIRONMENT
               "FORMATION_BIN=$<TARGET_FILE:formation>"
               "FORMATION_IO_FAULT_SHIM=$<TARGET_FILE:trainer_io_fault_shim>")
  add_dependencies(trainer_test_sigkill formation trainer_io_fault_shim)
  if(FORMATION_WITH_MPI)
    set_property(TEST trainer_test_sigkill APPEND PROPERTY LABELS mpi)
    set_property(TEST trainer_test_sigkill APPEND PROPERTY ENVIRONMENT
                 "FORMATION_MPIEXEC=${MPIEXEC_EXECUTABLE}")
  endif()
else()
  message(STATUS "trainer_test_io_faults, trainer_test_sigkill: not built (need Linux + glibc, no sanitizer)")
endif()
