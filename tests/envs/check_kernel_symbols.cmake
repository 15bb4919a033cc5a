# The AVX2/AVX-512 copies of the step must define nothing but their entry points: an out-of-line
# copy of an inline function (robot_model.h, fastmath.h, the standard library) compiled with
# -mavx2 could be the one the linker keeps for the baseline code too, which would then crash
# with an illegal instruction on a CPU without AVX2. [[gnu::flatten]] on the entry points
# inlines everything; this script fails when that stops being true.
# Usage: cmake -DNM=<nm> -DOBJECTS=<obj1|obj2|...> [-DKERNEL=<file prefix>]
#              [-DENTRIES=<entry point regex>] -P check_kernel_symbols.cmake
# KERNEL and ENTRIES default to the env step's (step_kernel, (step|observe)_block); the network
# kernels of formation::core pass mlp_kernels and mlp_(forward|to_row_major|weight_grad|input_grad).
if(NOT KERNEL)
  set(KERNEL step_kernel)
endif()
if(NOT ENTRIES)
  set(ENTRIES "(step|observe)_block")
endif()
string(REPLACE "|" ";" objects "${OBJECTS}")
set(checked 0)
foreach(obj IN LISTS objects)
  if(NOT obj MATCHES "${KERNEL}_(avx2|avx512)")
    continue()
  endif()
  set(isa ${CMAKE_MATCH_1})
  execute_process(COMMAND ${NM} --defined-only ${obj} OUTPUT_VARIABLE symbols RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "nm failed on ${obj}")
  endif()
  string(REPLACE "\n" ";" lines "${symbols}")
  foreach(line IN LISTS lines)
    # Global (upper-case type letter), weak (W/V) or unique (u) symbols are shared at link time.
    if(line MATCHES "^[0-9a-fA-F]* ([A-Zu]) (.*)$")
      set(name ${CMAKE_MATCH_2})
      if(NOT name MATCHES "${ENTRIES}_${isa}")
        message(FATAL_ERROR "${obj} defines the link-visible symbol ${name} (type "
                            "${CMAKE_MATCH_1}): an ${isa} copy of a shared function")
      endif()
      math(EXPR checked "${checked} + 1")
    endif()
  endforeach()
endforeach()
if(checked EQUAL 0)
  message(FATAL_ERROR "no ${KERNEL}_avx2/avx512 entry point found in: ${OBJECTS}")
endif()
message(STATUS "ISA kernels define only their entry points (${checked} symbols checked)")
