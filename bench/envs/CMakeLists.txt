formation_bench(bench_envs SOURCES bench_env_step.cpp bench_env_roofline.cpp LIBS formation::envs)
add_executable(envs_analytic_sweep analytic_sweep.cpp)
formation_defaults(envs_analytic_sweep)
target_link_libraries(envs_analytic_sweep PRIVATE formation::envs)
