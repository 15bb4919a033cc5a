# Installs the built tree into a temporary prefix and builds an outside project against it with
# find_package(formation), then runs it.
add_test(NAME install_find_package
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_install_test.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_CURRENT_SOURCE_DIR}/consumer ${CMAKE_CXX_COMPILER})
set_tests_properties(install_find_package PROPERTIES TIMEOUT 300 LABELS "install;slow"
                     RUN_SERIAL TRUE)
