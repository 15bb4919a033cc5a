# Unit tests of the trainer library, and end-to-end tests that run the real `formation` binary
# (its path is passed as FORMATION_BIN).
formation_test(trainer_test_config SOURCES test_config.cpp LIBS formation::trainer LABELS trainer
               TIMEOUT 60)
foreach(name cli resume determinism eval)
  formation_test(trainer_test_${name} SOURCES test_${name}.cpp LIBS formation::trainer
                 LABELS trainer TIMEOUT 300)
  set_property(TEST trainer_test_${name} APPEND PROPERTY ENVIRONMENT
               "FORMATION_BIN=$<TARGET_FILE:formation>")
  add_dependencies(trainer_test_${name} formation)
endforeach()
set_property(TEST trainer_test_resume APPEND PROPERTY LABELS slow)
