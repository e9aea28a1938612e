add_subdirectory(descriptor)
add_subdirectory(shard)
add_subdirectory(gateway)
