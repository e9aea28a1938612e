# benchmarks for system
