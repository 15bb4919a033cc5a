# Shared test support. formation_test_support is an OBJECT library on purpose: its objects are
# always linked into the test binary, so the interposed allocator is in place even where no
# symbol of it is referenced (a static archive member would be dropped).
add_library(formation_test_support OBJECT alloc_counter.cpp)
formation_defaults(formation_test_support)
target_include_directories(formation_test_support PUBLIC ${PROJECT_SOURCE_DIR}/tests)
