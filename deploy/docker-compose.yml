# Lightbone on one Docker host: descriptor, two shards (named volumes), gateway on 50051,
# shape on 50151 and reconstruct on 50152 (the CLI finds them at the gateway's port + 100/101).
#   docker compose -f deploy/docker-compose.yml up -d --build
#   lightbone --gateway 127.0.0.1:50051 stats
# The shard list is fixed: models are placed by a hash of their id over the shard count,
# so adding a shard to an existing catalogue would misroute the models already stored.
name: lightbone

x-lightbone: &lightbone
  image: lightbone:0.1.0
  restart: unless-stopped
  stop_grace_period: 20s
  stop_signal: SIGTERM

services:
  descriptor:
    <<: *lightbone
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    command: ["lightbone-descriptor", "--addr=0.0.0.0:50052", "--grace_ms=10000"]
    healthcheck:
      test: ["CMD", "lightbone", "health", "127.0.0.1:50052"]
      interval: 5s
      timeout: 5s
      retries: 5
      start_period: 20s

  shard-0:
    <<: *lightbone
    command: ["lightbone-shard", "--addr=0.0.0.0:50053", "--data_dir=/var/lib/lightbone/shard", "--grace_ms=10000"]
    volumes:
      - shard-0:/var/lib/lightbone/shard
    healthcheck:
      test: ["CMD", "lightbone", "health", "127.0.0.1:50053"]
      interval: 5s
      timeout: 5s
      retries: 5
      start_period: 60s

  shard-1:
    <<: *lightbone
    command: ["lightbone-shard", "--addr=0.0.0.0:50053", "--data_dir=/var/lib/lightbone/shard", "--grace_ms=10000"]
    volumes:
      - shard-1:/var/lib/lightbone/shard
    healthcheck:
      test: ["CMD", "lightbone", "health", "127.0.0.1:50053"]
      interval: 5s
      timeout: 5s
      retries: 5
      start_period: 60s

  gateway:
    <<: *lightbone
    command:
      - lightbone-gateway
      - --addr=0.0.0.0:50051
      - --descriptor=descriptor:50052
      - --shards=shard-0:50053,shard-1:50053
      - --grace_ms=10000
    ports:
      - "50051:50051"
    depends_on:
      descriptor:
        condition: service_healthy
      shard-0:
        condition: service_healthy
      shard-1:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "lightbone", "health", "127.0.0.1:50051"]
      interval: 5s
      timeout: 5s
      retries: 5
      start_period: 10s

  shape:
    <<: *lightbone
    command: ["lightbone-shape", "--addr=0.0.0.0:50151", "--grace_ms=10000"]
    ports:
      - "50151:50151"
    healthcheck:
      test: ["CMD", "lightbone", "health", "127.0.0.1:50151"]
      interval: 5s
      timeout: 5s
      retries: 5
      start_period: 10s

  reconstruct:
    <<: *lightbone
    command: ["lightbone-reconstruct", "--addr=0.0.0.0:50152", "--grace_ms=10000"]
    ports:
      - "50152:50152"
    healthcheck:
      test: ["CMD", "lightbone", "health", "127.0.0.1:50152"]
      interval: 5s
      timeout: 5s
      retries: 5
      start_period: 10s

volumes:
  shard-0:
  shard-1:
