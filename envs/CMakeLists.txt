# formation::envs_model: the robot-side model (parameters, validation, kinematics, consensus,
# observation). Links only formation::core: the deploy module on the robots links it.
add_library(formation_envs_model STATIC src/formation_params.cpp)
add_library(formation::envs_model ALIAS formation_envs_model)
set_target_properties(formation_envs_model PROPERTIES EXPORT_NAME envs_model
                                                      POSITION_INDEPENDENT_CODE ON)
formation_defaults(formation_envs_model)
target_include_directories(formation_envs_model PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(formation_envs_model PUBLIC formation::core)

# formation::envs: the batched environment, the scalar reference step and the analytic
# controller, parallel over fixed blocks of formations (formation::par's Executor). It does not
# link the learner (formation::lib): the top-level CMakeLists.txt checks that.
add_library(formation_envs STATIC src/formation_batch.cpp src/step_kernel_baseline.cpp
                                  src/reference_step.cpp src/analytic_controller.cpp
                                  src/batch_checkpoint.cpp)
add_library(formation::envs ALIAS formation_envs)
set_target_properties(formation_envs PROPERTIES EXPORT_NAME envs POSITION_INDEPENDENT_CODE ON)
formation_defaults(formation_envs)
target_link_libraries(formation_envs PUBLIC formation::envs_model formation::par)
# The batched loops need two flags that change no result, only what GCC may assume:
#  -fno-math-errno     sqrt becomes one instruction instead of a branch to a call that may set
#                      errno (sqrt is correctly rounded either way);
#  -fno-trapping-math  GCC may evaluate both arms of a float select (wrap_angle, the clips),
#                      i.e. if-convert and vectorize; we never read floating-point exception flags.
# No reassociation, no contraction, no finite-math assumption (those would change bits). The
# scalar reference (reference_step.cpp) is compiled WITHOUT them and the tests require bitwise
# equality with the batch, which checks that claim.
set(FORMATION_ENVS_VECTOR_FLAGS -fno-math-errno -fno-trapping-math)
# Set FORMATION_ENVS_VEC_REPORT=ON to print GCC's vectorization report for the step.
option(FORMATION_ENVS_VEC_REPORT "Print -fopt-info-vec for the environment step" OFF)
if(FORMATION_ENVS_VEC_REPORT)
  list(APPEND FORMATION_ENVS_VECTOR_FLAGS -fopt-info-vec-optimized -fopt-info-vec-missed)
endif()
set_source_files_properties(src/formation_batch.cpp src/step_kernel_baseline.cpp
                            src/analytic_controller.cpp PROPERTIES
                            COMPILE_OPTIONS "${FORMATION_ENVS_VECTOR_FLAGS}")
# Runtime ISA dispatch (docs/envs.md): the block step compiled twice more, for AVX2 and AVX-512,
# picked at construction with __builtin_cpu_supports. -mno-fma and -ffp-contract=off (again, on
# purpose): no fused multiply-add, so every vector width rounds every operation the same.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_sources(formation_envs PRIVATE src/step_kernel_avx2.cpp src/step_kernel_avx512.cpp)
  target_compile_definitions(formation_envs PRIVATE FORMATION_ENVS_X86_KERNELS=1)
  set(FORMATION_ENVS_NO_FMA -mno-fma -ffp-contract=off)
  set_source_files_properties(src/step_kernel_avx2.cpp PROPERTIES COMPILE_OPTIONS
                              "${FORMATION_ENVS_VECTOR_FLAGS};-mavx2;${FORMATION_ENVS_NO_FMA}")
  set_source_files_properties(src/step_kernel_avx512.cpp PROPERTIES COMPILE_OPTIONS
    "${FORMATION_ENVS_VECTOR_FLAGS};-mavx512f;-mavx512vl;-mavx512dq;-mavx512bw;-mprefer-vector-width=512;${FORMATION_ENVS_NO_FMA}")
else()
  target_compile_definitions(formation_envs PRIVATE FORMATION_ENVS_X86_KERNELS=0)
endif()

install(TARGETS formation_envs_model formation_envs EXPORT formationTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
