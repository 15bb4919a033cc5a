formation_bench(bench_io SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/bench_io.cpp LIBS formation::lib)
