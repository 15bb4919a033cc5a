# The environment's tests (label envs), one binary each. test_allocations links the shared
# counting allocator (tests/support).
file(GLOB FORMATION_ENVS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${FORMATION_ENVS_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  formation_test(envs_${name} SOURCES ${src} LIBS formation::envs LABELS envs TIMEOUT 120)
  # Tests compare float results with double closed forms on purpose.
  target_compile_options(envs_${name} PRIVATE -Wno-double-promotion)
  if(name STREQUAL "test_allocations")
    target_link_libraries(envs_${name} PRIVATE formation_test_support)
  endif()
endforeach()
