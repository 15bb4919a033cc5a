# One folder of benchmarks per part; each has its own CMakeLists.txt. Built always, run by hand
# (tools/bench.sh), JSON output.
foreach(part machine lib io learner envs trainer deploy)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
