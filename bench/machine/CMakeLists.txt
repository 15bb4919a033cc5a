formation_bench(bench_machine SOURCES bench_machine.cpp LIBS formation::lib)
