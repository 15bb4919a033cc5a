formation_bench(bench_trainer SOURCES bench_train_iteration.cpp bench_rollout.cpp LIBS formation::trainer
                benchmark::benchmark_main)
# The main job's iteration with its updates spread over MPI ranks (run it under mpirun).
formation_bench(bench_trainer_ranks SOURCES bench_train_ranks.cpp LIBS formation::trainer)
