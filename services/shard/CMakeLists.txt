# lightbone-shard
