# The environment's tests (label envs). test_allocations gets its own binary: it replaces the
# global operator new/delete with counting versions.
file(GLOB FORMATION_ENVS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${FORMATION_ENVS_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  formation_test(envs_${name} SOURCES ${src} LIBS formation::envs LABELS envs TIMEOUT 120)
  # Tests compare float results with double closed forms on purpose.
  target_compile_options(envs_${name} PRIVATE -Wno-double-promotion)
endforeach()
