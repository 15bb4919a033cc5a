# The environment's tests (label envs), one binary each. test_allocations and the shared env
# test set (env_conformance.h, instantiated by test_*_conformance.cpp) link the counting
# allocator (tests/support).
file(GLOB FORMATION_ENVS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${FORMATION_ENVS_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  formation_test(envs_${name} SOURCES ${src} LIBS formation::envs LABELS envs TIMEOUT 120)
  # Tests compare float results with double closed forms on purpose.
  target_compile_options(envs_${name} PRIVATE -Wno-double-promotion)
  if(name STREQUAL "test_allocations" OR name MATCHES "_conformance$")
    target_link_libraries(envs_${name} PRIVATE formation_test_support)
  endif()
endforeach()
# The AVX copies of the step export nothing but their entry points (check_kernel_symbols.cmake).
if(CMAKE_NM AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  add_test(NAME envs_kernel_symbols
           COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM}
                   "-DOBJECTS=$<JOIN:$<TARGET_OBJECTS:formation_envs>,|>"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_kernel_symbols.cmake)
  set_tests_properties(envs_kernel_symbols PROPERTIES LABELS envs)
endif()
