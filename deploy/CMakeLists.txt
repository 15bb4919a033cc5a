# formation::deploy: the ROS-free robot side (actor export, agent model, safety gate, simulated
# fleet). Links formation::core and formation::envs_model only: no learner, TBB or OpenMP.
#
# Its implementation is C++20, but its public headers (robot_controller.h, safety_gate.h,
# fleet_sim.h, messages.h) are C++17-clean and its dependencies are PRIVATE, so the ROS node links
# it while being compiled as C++17 (Debian's ROS message headers do not compile as C++20).
add_library(formation_deploy STATIC src/safety_gate.cpp src/fleet_sim.cpp src/agent_model.cpp
                                    src/robot_controller.cpp src/messages.cpp)
add_library(formation::deploy ALIAS formation_deploy)
set_target_properties(formation_deploy PROPERTIES EXPORT_NAME deploy POSITION_INDEPENDENT_CODE ON)
formation_defaults(formation_deploy)
# formation_defaults makes cxx_std_20 a PUBLIC requirement; this target's consumers may be C++17.
set_property(TARGET formation_deploy PROPERTY INTERFACE_COMPILE_FEATURES "")
set_target_properties(formation_deploy PROPERTIES CXX_STANDARD 20 CXX_STANDARD_REQUIRED ON)
target_include_directories(formation_deploy PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(formation_deploy PRIVATE formation::core formation::envs_model
                                               Eigen3::Eigen)

# ---- the ROS 1 nodes (FORMATION_BUILD_ROS_NODE = AUTO | ON | OFF) ------------------------------
set(FORMATION_DEPLOY_ROS FALSE)
formation_tristate(FORMATION_BUILD_ROS_NODE ros_mode)
if(NOT ros_mode STREQUAL "OFF")
  find_package(PkgConfig)
  if(PkgConfig_FOUND)
    pkg_check_modules(FORMATION_ROS IMPORTED_TARGET roscpp std_msgs geometry_msgs nav_msgs)
  endif()
  if(FORMATION_ROS_FOUND)
    set(FORMATION_DEPLOY_ROS TRUE)
  elseif(ros_mode STREQUAL "ON")
    message(FATAL_ERROR "FORMATION_BUILD_ROS_NODE=ON but roscpp/std_msgs/geometry_msgs/nav_msgs "
                        "were not found by pkg-config (run tools/setup.sh)")
  else()
    message(STATUS "formation: ROS 1 not found, the deploy node is not built")
  endif()
endif()
set(FORMATION_DEPLOY_ROS ${FORMATION_DEPLOY_ROS} PARENT_SCOPE)

if(FORMATION_DEPLOY_ROS)
  # roslaunch finds executables by searching the package directory (ROS_PACKAGE_PATH) for them,
  # so the nodes and a package.xml live together in ${FORMATION_ROS_PACKAGE_DIR}.
  set(FORMATION_ROS_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/ros_package/formation_deploy)
  set(FORMATION_ROS_PACKAGE_DIR ${FORMATION_ROS_PACKAGE_DIR} PARENT_SCOPE)
  configure_file(ros/package.xml.in ${FORMATION_ROS_PACKAGE_DIR}/package.xml @ONLY)
  foreach(node deploy_node p3dx_fleet_node)
    add_executable(${node} ros/${node}.cpp)
    formation_defaults(${node} CXX17)
    target_link_libraries(${node} PRIVATE formation::deploy PkgConfig::FORMATION_ROS)
    set_target_properties(${node} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${FORMATION_ROS_PACKAGE_DIR})
  endforeach()
  file(COPY launch DESTINATION ${FORMATION_ROS_PACKAGE_DIR})
endif()

install(TARGETS formation_deploy EXPORT formationTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
