motorlab_add_bench(bench_core SOURCES bench_core.cpp LIBS motorlab_core_host)
