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
# 1000 trainer-sized updates: 3 s of CPU in release, 85 s under ASan + UBSan, the asan run's long
# pole and near its timeout on a loaded machine. The asan preset leaves it out (label
# heavy_under_asan); its update path, the censored fit included, runs under ASan in
# learner_test_maddpg_inferred and learner_test_maddpg_reference.
set_property(TEST learner_test_maddpg_approx_fit APPEND PROPERTY LABELS heavy_under_asan)
