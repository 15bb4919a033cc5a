# io: checkpoint files, MLP inference, actor export, replay buffer. Every binary links the
# allocation counter (it interposes malloc, so it must be in every test binary that uses it).
file(GLOB FORMATION_IO_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${FORMATION_IO_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  formation_test(io_${name} SOURCES ${src} ${CMAKE_CURRENT_SOURCE_DIR}/alloc_counter.cpp
                 LIBS formation::lib LABELS io TIMEOUT 120)
endforeach()
