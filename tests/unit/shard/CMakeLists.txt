# tests for shard
