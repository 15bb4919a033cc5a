# One folder of tests per part; each has its own CMakeLists.txt.
foreach(part support lib io learner envs trainer deploy install clang fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
