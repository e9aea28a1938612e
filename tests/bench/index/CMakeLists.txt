# benchmarks for index
