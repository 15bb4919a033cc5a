# Learner tests: nn math, Adam, MADDPG. test_slow_*.cpp files get the label `slow` as well.
file(GLOB FORMATION_LEARNER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${FORMATION_LEARNER_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  if(name MATCHES "^test_slow_")
    formation_test(learner_${name} SOURCES ${src} LIBS formation::lib LABELS "learner;slow")
  else()
    formation_test(learner_${name} SOURCES ${src} LIBS formation::lib LABELS learner)
  endif()
  if(name STREQUAL "test_maddpg_alloc")  # counts heap allocations
    target_link_libraries(learner_${name} PRIVATE formation_test_support)
  endif()
endforeach()
