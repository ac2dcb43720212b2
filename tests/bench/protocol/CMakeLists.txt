# benchmarks for core/protocol
motorlab_add_bench(bench_protocol SOURCES bench_protocol.cpp LIBS motorlab_core)
