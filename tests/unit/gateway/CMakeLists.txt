# Gateway: routing and merge (pure), and the gateway over a real in-process cluster.
lightbone_add_test(NAME gateway_routing_test SRCS routing_test.cc merge_test.cc
  DEPS lightbone_gateway_service lightbone_gateway_routing)
lightbone_add_test(NAME gateway_cluster_test SRCS cluster_test.cc
  DEPS lightbone_gateway_service lightbone_descriptor_service lightbone_shard_service
       lightbone_mesh lightbone_server lightbone_test_util)
# Gateway forwarding of query orientations (extra_lfd) and exhaustive to a real shard.
lightbone_add_test(NAME gateway_forwarding_test SRCS forwarding_test.cc
  DEPS lightbone_gateway_service lightbone_descriptor_service lightbone_shard_service
       lightbone_mesh lightbone_server lightbone_test_util)
# Skeleton signatures at ingest and the LightField + skeleton re-ranking, through a real
# cluster with a shape service (skeleton_rerank_test.cc).
lightbone_add_test(NAME gateway_skeleton_rerank_test SRCS skeleton_rerank_test.cc
  DEPS lightbone_gateway_service lightbone_descriptor_service lightbone_shard_service
       lightbone_shape_service lightbone_mesh lightbone_server lightbone_test_util)
