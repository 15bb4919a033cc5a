formation_bench(bench_envs SOURCES bench_env_step.cpp LIBS formation::envs)
