# benchmarks for lfd
