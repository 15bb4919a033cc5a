formation_bench(bench_trainer SOURCES bench_train_iteration.cpp LIBS formation::trainer
                benchmark::benchmark_main)
