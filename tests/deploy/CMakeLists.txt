# deploy: the robot side. Plain GoogleTest for the ROS-free core; bash tests with a real
# rosmaster (label ros) when the ROS nodes are built.
formation_test(deploy_test_safety_gate SOURCES test_safety_gate.cpp LIBS formation::deploy
               LABELS deploy)
formation_test(deploy_test_fleet_sim SOURCES test_fleet_sim.cpp LIBS formation::deploy
               LABELS deploy)
formation_test(deploy_test_robot_controller SOURCES test_robot_controller.cpp alloc_counter.cpp
               LIBS formation::deploy formation::envs_model formation::core LABELS deploy)
formation_test(deploy_test_equivalence SOURCES test_equivalence.cpp
               LIBS formation::deploy formation::envs LABELS deploy)
