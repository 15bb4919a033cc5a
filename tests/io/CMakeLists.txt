# io: checkpoint files, MLP inference, actor export, replay buffer. Every binary links the
# shared allocation counter (tests/support: it interposes malloc, so it must be in every test
# binary that uses it).
file(GLOB FORMATION_IO_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${FORMATION_IO_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  formation_test(io_${name} SOURCES ${src}
                 LIBS formation::lib formation_test_support LABELS io TIMEOUT 120)
endforeach()
# Files of earlier builds that must load and re-save to the same bytes (tests/data/README.md).
target_compile_definitions(io_test_actor_export PRIVATE
                           FORMATION_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/../data")
