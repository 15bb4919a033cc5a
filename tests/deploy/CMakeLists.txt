# deploy: the robot side. Plain GoogleTest for the ROS-free core; bash tests with a real
# rosmaster (label ros) when the ROS nodes are built.
formation_test(deploy_test_safety_gate SOURCES test_safety_gate.cpp LIBS formation::deploy
               LABELS deploy)
formation_test(deploy_test_fleet_sim SOURCES test_fleet_sim.cpp LIBS formation::deploy
               LABELS deploy)
formation_test(deploy_test_messages SOURCES test_messages.cpp LIBS formation::deploy
               LABELS deploy)
formation_test(deploy_test_robot_controller SOURCES test_robot_controller.cpp
               LIBS formation::deploy formation::envs_model formation::core formation_test_support
               LABELS deploy)
formation_test(deploy_test_equivalence SOURCES test_equivalence.cpp
               LIBS formation::deploy formation::envs LABELS deploy)
formation_test(deploy_test_closed_loop SOURCES test_closed_loop.cpp LIBS formation::deploy
               LABELS deploy)
target_compile_definitions(deploy_test_closed_loop PRIVATE
  FORMATION_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/../data")
formation_test(deploy_test_export_params SOURCES test_export_params.cpp
               LIBS formation::deploy formation::envs_model formation::core LABELS deploy)

# ---- ROS tests: a real rosmaster on a free loopback port per test --------------------------------
add_executable(deploy_write_test_actor write_test_actor.cpp)
formation_defaults(deploy_write_test_actor)
target_link_libraries(deploy_write_test_actor PRIVATE formation::deploy formation::envs_model
                                                      formation::core)
if(FORMATION_DEPLOY_ROS)
  set(ros_env "DEPLOY_PKG_DIR=${FORMATION_ROS_PACKAGE_DIR}"
              "WRITE_TEST_ACTOR=$<TARGET_FILE:deploy_write_test_actor>"
              "CHECK_BAG=${CMAKE_CURRENT_SOURCE_DIR}/ros/check_bag.py"
              "TEST_DATA=${CMAKE_CURRENT_SOURCE_DIR}/../data"
              "LAUNCH_DIR=${PROJECT_SOURCE_DIR}/deploy/launch")
  foreach(test bad_config watchdog end_to_end)
    add_test(NAME deploy_ros_${test} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ros/test_ros_${test}.sh)
    set_tests_properties(deploy_ros_${test} PROPERTIES LABELS "deploy;ros" TIMEOUT 150
                         ENVIRONMENT "${ros_env}")
  endforeach()
  set_tests_properties(deploy_ros_end_to_end deploy_ros_watchdog PROPERTIES LABELS "deploy;ros;slow")
  # Five episodes of about 30 s each (restart, 25 s recording, checks).
  set_tests_properties(deploy_ros_end_to_end PROPERTIES TIMEOUT 420)
endif()
