formation_bench(bench_deploy SOURCES bm_actor_tick.cpp
                LIBS formation::deploy formation::envs_model formation::core)
