# formation::trainer: config, run directory, training loop, evaluation; `formation` the CLI.
file(GLOB FORMATION_TRAINER_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(formation_trainer STATIC ${FORMATION_TRAINER_SOURCES})
add_library(formation::trainer ALIAS formation_trainer)
formation_defaults(formation_trainer)
# GCC 12 reports false -Wrestrict positives on std::string concatenation (GCC bug 105329).
target_compile_options(formation_trainer PRIVATE -Wno-restrict)
target_include_directories(formation_trainer PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(formation_trainer PUBLIC formation::envs formation::lib CLI11::CLI11
                                        PRIVATE formation::deploy)
# Where `formation train` finds tools/plot_run.py for the learning curve.
target_compile_definitions(formation_trainer PRIVATE
  FORMATION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(formation main.cpp)
formation_defaults(formation)
target_link_libraries(formation PRIVATE formation::trainer)
install(TARGETS formation RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
