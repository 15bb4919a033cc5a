# formation::core: random streams, fast math, build info, checkpoint files, MLP inference and the
# actor export. No threading runtime: deploy/ links it on the robots.
configure_file(core/include/formation/core/build_info.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/formation/core/build_info.h @ONLY)
file(GLOB FORMATION_CORE_SOURCES CONFIGURE_DEPENDS core/src/*.cpp)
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
