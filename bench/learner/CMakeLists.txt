formation_bench(learner_bench SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/bench_learner.cpp
                LIBS formation::lib)
