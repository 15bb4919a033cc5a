# Helpers that give every formation target the same language level, warnings and floating-point
# contract. The floating-point flags are PRIVATE on purpose: a consumer of the installed library
# keeps its own flags (rl-tools' INTERFACE fast-math flags are what not to do).

set(FORMATION_FP_FLAGS -ffp-contract=off -fno-fast-math)
set(FORMATION_ARCH_FLAGS -march=${FORMATION_ISA})
set(FORMATION_WARNING_FLAGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align
    -Woverloaded-virtual -Wnull-dereference -Wdouble-promotion -Wimplicit-fallthrough)
if(FORMATION_WARNINGS_AS_ERRORS)
  list(APPEND FORMATION_WARNING_FLAGS -Werror)
endif()

# formation_defaults(<target> [CXX17]): C++20 by default; CXX17 for translation units that include
# Debian's ROS message headers (they do not compile as C++20).
function(formation_defaults target)
  cmake_parse_arguments(ARG "CXX17" "" "" ${ARGN})
  if(ARG_CXX17)
    set_target_properties(${target} PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON
                                               CXX_EXTENSIONS OFF)
  else()
    target_compile_features(${target} PUBLIC cxx_std_20)
    set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)
  endif()
  target_compile_options(${target} PRIVATE ${FORMATION_WARNING_FLAGS} ${FORMATION_FP_FLAGS}
                                           ${FORMATION_ARCH_FLAGS})
  # Eigen's own threading changes bits with the thread count: parallelism is ours, over blocks.
  get_target_property(kind ${target} TYPE)
  if(kind STREQUAL "INTERFACE_LIBRARY")
    target_compile_definitions(${target} INTERFACE EIGEN_DONT_PARALLELIZE)
  else()
    target_compile_definitions(${target} PUBLIC EIGEN_DONT_PARALLELIZE)
  endif()
  if(FORMATION_DEBUG_NAN_FILL)
    target_compile_definitions(${target} PRIVATE FORMATION_DEBUG_NAN_FILL=1)
  endif()
endfunction()

# formation_test(<name> SOURCES ... LIBS ... [LABELS ...] [TIMEOUT s]): one GoogleTest binary.
function(formation_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  formation_defaults(${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_test(NAME ${name} COMMAND ${name} --gtest_color=no)
  # ctest runs tests side by side on 2 cores: OpenMP's default spin-waiting at barriers then
  # burns the core a descheduled partner thread needs, and every multi-threaded test crawls.
  set_tests_properties(${name} PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}"
                                          ENVIRONMENT "OMP_WAIT_POLICY=passive")
endfunction()

# formation_bench(<name> SOURCES ... LIBS ...): a Google Benchmark program; built always, run by hand.
function(formation_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  formation_defaults(${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark)
endfunction()

string(REPLACE ";" " " FORMATION_FP_FLAGS_STR "${FORMATION_FP_FLAGS}")

# The upper-cased value of an AUTO | ON | OFF cache option, in `out`; any other value is a fatal
# error that names the option and the valid values.
function(formation_tristate option out)
  string(TOUPPER "${${option}}" mode)
  if(NOT mode MATCHES "^(AUTO|ON|OFF)$")
    message(FATAL_ERROR "${option} = '${${option}}': valid values are AUTO, ON, OFF")
  endif()
  set(${out} ${mode} PARENT_SCOPE)
endfunction()

# Every target `target` links, directly or through other targets (PRIVATE and INTERFACE
# dependencies alike), with ALIAS names resolved, in `out`. Entries that are generator
# expressions other than $<LINK_ONLY:...> are skipped (the project's targets use none).
function(formation_unalias variable)
  get_target_property(aliased ${${variable}} ALIASED_TARGET)
  if(aliased)
    set(${variable} ${aliased} PARENT_SCOPE)
  endif()
endfunction()

function(formation_link_closure target out)
  set(seen "")
  set(todo ${target})
  while(todo)
    list(POP_FRONT todo t)
    if(NOT TARGET ${t})
      continue()
    endif()
    formation_unalias(t)
    if(t IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${t})
    set(properties INTERFACE_LINK_LIBRARIES)
    get_target_property(imported ${t} IMPORTED)
    get_target_property(kind ${t} TYPE)
    if(NOT imported AND NOT kind STREQUAL "INTERFACE_LIBRARY")
      list(APPEND properties LINK_LIBRARIES)
    endif()
    foreach(property ${properties})
      get_target_property(libs ${t} ${property})
      if(NOT libs)
        continue()
      endif()
      foreach(lib ${libs})
        string(REGEX REPLACE "^\\$<LINK_ONLY:(.+)>$" "\\1" lib "${lib}")
        if(NOT lib MATCHES "^(\\$<|::@)")
          list(APPEND todo ${lib})
        endif()
      endforeach()
    endforeach()
  endwhile()
  list(REMOVE_ITEM seen ${target})
  set(${out} ${seen} PARENT_SCOPE)
endfunction()

# formation_forbid_link(<target> <why> <forbidden target>...): a fatal configure error when
# `target` links any of the forbidden targets, directly or indirectly. Keeps the layering of the
# libraries from eroding one convenient target_link_libraries at a time.
function(formation_forbid_link target why)
  formation_unalias(target)
  formation_link_closure(${target} closure)
  foreach(forbidden ${ARGN})
    if(NOT TARGET ${forbidden})
      continue()
    endif()
    formation_unalias(forbidden)
    if(forbidden IN_LIST closure)
      list(JOIN closure ", " closure_text)
      message(FATAL_ERROR "${target} links ${forbidden}, which it must not (${why}); it links: "
                          "${closure_text}")
    endif()
  endforeach()
endfunction()
