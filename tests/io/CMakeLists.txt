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
# The AVX copies of the network and optimizer kernels export nothing but their entry points (the
# env step's check, tests/envs/check_kernel_symbols.cmake, on formation::core's objects).
if(CMAKE_NM AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  add_test(NAME io_mlp_kernel_symbols
           COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM}
                   "-DOBJECTS=$<JOIN:$<TARGET_OBJECTS:formation_core>,|>" -DKERNEL=mlp_kernels
                   "-DENTRIES=mlp_(forward|to_row_major|weight_grad|input_grad)"
                   -P ${PROJECT_SOURCE_DIR}/tests/envs/check_kernel_symbols.cmake)
  add_test(NAME io_optimizer_kernel_symbols
           COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM}
                   "-DOBJECTS=$<JOIN:$<TARGET_OBJECTS:formation_core>,|>" -DKERNEL=optimizer_kernels
                   "-DENTRIES=optimizer_(sum_rows_and_squares|adam_polyak)"
                   -P ${PROJECT_SOURCE_DIR}/tests/envs/check_kernel_symbols.cmake)
  set_tests_properties(io_mlp_kernel_symbols io_optimizer_kernel_symbols PROPERTIES LABELS io)
endif()
