# The second compiler (label clang, and slow: it builds the trainer once more, a few minutes on
# 2 cores with an empty ccache): test_clang_weights.sh builds `formation` with Clang under
# <build>/clang and compares the weights of a short training run with this build's. Skipped,
# with the reason printed, when clang++ is not installed.
add_test(NAME clang_same_weights COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_clang_weights.sh)
set_tests_properties(clang_same_weights PROPERTIES LABELS "clang;slow" TIMEOUT 1800
  SKIP_RETURN_CODE 77
  ENVIRONMENT "FORMATION_BIN=$<TARGET_FILE:formation>;SOURCE_DIR=${PROJECT_SOURCE_DIR};CLANG_BUILD_DIR=${CMAKE_BINARY_DIR}/clang")
