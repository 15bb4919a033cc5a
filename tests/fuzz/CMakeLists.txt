# Fuzz targets of every parser of outside input (tests/fuzz/README.md, docs/fuzzing.md).
# Each fuzz_<target>.cpp defines LLVMFuzzerTestOneInput and is built two ways:
#   FORMATION_BUILD_FUZZ (the fuzz preset: clang++, ASan + UBSan): fuzz_<target>, linked with
#     libFuzzer; tools/fuzz.sh runs them;
#   FORMATION_BUILD_TESTS (any build): fuzz_corpus_<target>, linked with corpus_driver.cpp, and
#     the ctest fuzz_corpus_<target> (label fuzz) that runs the committed corpus and the seeds
#     fuzz_make_seeds writes with this build.
set(FORMATION_FUZZ_TARGETS full_checkpoint maddpg_checkpoint actor_export deploy_actor config_toml
                           cli metrics deploy_messages)
set(fuzz_libs_full_checkpoint formation::trainer)
set(fuzz_libs_maddpg_checkpoint formation::lib)
set(fuzz_libs_actor_export formation::core formation::envs_model)
set(fuzz_libs_deploy_actor formation::deploy)
set(fuzz_libs_config_toml formation::trainer)
set(fuzz_libs_cli formation::trainer)
set(fuzz_libs_metrics formation::trainer)
set(fuzz_libs_deploy_messages formation::deploy formation::envs_model formation::core)

function(formation_fuzz_executable name target)
  add_executable(${name} fuzz_${target}.cpp ${ARGN})
  formation_defaults(${name})
  target_link_libraries(${name} PRIVATE ${fuzz_libs_${target}})
  target_include_directories(${name} PRIVATE ${XXHASH_INCLUDE_DIR})
endfunction()

# The seeds: written by this build's own writers (make_seeds.cpp).
add_executable(fuzz_make_seeds make_seeds.cpp)
formation_defaults(fuzz_make_seeds)
target_link_libraries(fuzz_make_seeds PRIVATE formation::trainer formation::lib formation::deploy)
set(FORMATION_FUZZ_SEED_DIR ${CMAKE_CURRENT_BINARY_DIR}/seeds)

if(FORMATION_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FORMATION_BUILD_FUZZ=ON needs clang++ (libFuzzer); the compiler is "
                        "${CMAKE_CXX_COMPILER_ID} (use the fuzz preset: cmake --preset fuzz)")
  endif()
  set(fuzz_all "")
  foreach(target ${FORMATION_FUZZ_TARGETS})
    formation_fuzz_executable(fuzz_${target} ${target})
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
    list(APPEND fuzz_all fuzz_${target})
  endforeach()
  # What tools/fuzz.sh builds: the targets and the seed writer, nothing else.
  add_custom_target(fuzz_targets DEPENDS ${fuzz_all} fuzz_make_seeds)
endif()

if(FORMATION_BUILD_TESTS)
  add_test(NAME fuzz_make_seeds COMMAND fuzz_make_seeds ${FORMATION_FUZZ_SEED_DIR})
  set_tests_properties(fuzz_make_seeds PROPERTIES LABELS fuzz TIMEOUT 60
                                                  FIXTURES_SETUP fuzz_seeds)
  foreach(target ${FORMATION_FUZZ_TARGETS})
    formation_fuzz_executable(fuzz_corpus_${target} ${target} corpus_driver.cpp)
    add_test(NAME fuzz_corpus_${target}
             COMMAND fuzz_corpus_${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target}
                     ${FORMATION_FUZZ_SEED_DIR}/${target})
    set_tests_properties(fuzz_corpus_${target} PROPERTIES LABELS fuzz TIMEOUT 120
                                                          FIXTURES_REQUIRED fuzz_seeds)
  endforeach()
endif()
