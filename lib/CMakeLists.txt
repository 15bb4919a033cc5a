# formation::core: random streams, fast math, build info, checkpoint files, MLP inference and the
# actor export. No threading runtime: deploy/ links it on the robots.
configure_file(core/include/formation/core/build_info.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/formation/core/build_info.h @ONLY)
file(GLOB FORMATION_CORE_SOURCES CONFIGURE_DEPENDS core/src/*.cpp)
list(FILTER FORMATION_CORE_SOURCES EXCLUDE REGEX "(mlp|optimizer)_kernels_avx(2|512)\\.cpp$")
add_library(formation_core STATIC ${FORMATION_CORE_SOURCES})
add_library(formation::core ALIAS formation_core)
set_target_properties(formation_core PROPERTIES EXPORT_NAME core POSITION_INDEPENDENT_CODE ON)
formation_defaults(formation_core)
target_include_directories(formation_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/core/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
  $<BUILD_INTERFACE:${RANDOM123_INCLUDE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(formation_core PRIVATE ${XXHASH_INCLUDE_DIR})
target_link_libraries(formation_core PUBLIC Eigen3::Eigen cereal::cereal PRIVATE OpenSSL::Crypto)
# The network kernels (core/src/mlp_kernels_*.cpp, docs/learner.md "Matrix-product kernels") and
# the optimizer step's (core/src/optimizer_kernels_*.cpp): compiled for the baseline and, on
# x86-64, for AVX2 and AVX-512, picked at run time like the env step (envs/CMakeLists.txt).
# -mno-fma and -ffp-contract=off (again, on purpose): no fused multiply-add, so every vector width
# rounds every operation the same. -fno-math-errno and -fno-trapping-math change no result, only
# what the compiler may assume (as for the env step).
set(FORMATION_MLP_KERNEL_FLAGS -fno-math-errno -fno-trapping-math -mno-fma -ffp-contract=off)
set_source_files_properties(core/src/mlp_kernels_baseline.cpp core/src/optimizer_kernels_baseline.cpp
                            PROPERTIES COMPILE_OPTIONS "${FORMATION_MLP_KERNEL_FLAGS}")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_sources(formation_core PRIVATE core/src/mlp_kernels_avx2.cpp core/src/mlp_kernels_avx512.cpp
                                        core/src/optimizer_kernels_avx2.cpp
                                        core/src/optimizer_kernels_avx512.cpp)
  target_compile_definitions(formation_core PRIVATE FORMATION_X86_KERNELS=1)
  set_source_files_properties(core/src/mlp_kernels_avx2.cpp core/src/optimizer_kernels_avx2.cpp
                              PROPERTIES COMPILE_OPTIONS "${FORMATION_MLP_KERNEL_FLAGS};-mavx2")
  set_source_files_properties(core/src/mlp_kernels_avx512.cpp core/src/optimizer_kernels_avx512.cpp
                              PROPERTIES COMPILE_OPTIONS
    "${FORMATION_MLP_KERNEL_FLAGS};-mavx512f;-mavx512vl;-mavx512dq;-mavx512bw;-mprefer-vector-width=512")
else()
  target_compile_definitions(formation_core PRIVATE FORMATION_X86_KERNELS=0)
endif()

# formation::par: the deterministic parallel executor (fixed blocks, fixed reduction trees) and
# the rank group interface. What the batched environment needs from threading, without the
# learner.
add_library(formation_par STATIC par/src/parallel.cpp)
add_library(formation::par ALIAS formation_par)
set_target_properties(formation_par PROPERTIES EXPORT_NAME par POSITION_INDEPENDENT_CODE ON)
formation_defaults(formation_par)
target_include_directories(formation_par PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/par/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(formation_par PUBLIC TBB::tbb OpenMP::OpenMP_CXX)

# formation::lib: networks, Adam, replay, MADDPG, learner checkpoints.
file(GLOB_RECURSE FORMATION_LIB_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(formation_lib STATIC ${FORMATION_LIB_SOURCES})
add_library(formation::lib ALIAS formation_lib)
set_target_properties(formation_lib PROPERTIES EXPORT_NAME lib POSITION_INDEPENDENT_CODE ON)
formation_defaults(formation_lib)
target_include_directories(formation_lib PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(formation_lib PUBLIC formation::core formation::par)

install(TARGETS formation_core formation_par formation_lib EXPORT formationTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY core/include/ par/include/ include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.h")
install(DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/generated/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
