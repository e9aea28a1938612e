# Lightbone's image: every binary (the three services and the `lightbone` CLI) on
# debian:bookworm-slim with only their runtime libraries.
#   docker build -f deploy/Dockerfile -t lightbone:0.1.0 .        (from the repository root)
# Stage 1 runs the same scripts as a developer machine and CI (deploy/install-deps.sh, then
# the CMake superbuild); stage 2 installs the runtime libraries listed in
# DEPENDENCIES.md "Deploy images" and copies build/bin/lightbone*.

FROM debian:bookworm AS build
WORKDIR /src
# Dependencies first: this layer is reused until install-deps.sh changes.
COPY deploy/install-deps.sh deploy/install-deps.sh
RUN bash deploy/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
RUN rm -rf build \
 && cmake -S . -B build -DCMAKE_BUILD_TYPE=Release \
      -DLIGHTBONE_BUILD_TESTS=OFF -DLIGHTBONE_BUILD_BENCHMARKS=OFF \
 && cmake --build build -j"$(nproc)" \
 && strip build/bin/lightbone*

FROM debian:bookworm-slim AS runtime
# Runtime libraries only: gRPC + protobuf (+ abseil, pulled in), OSMesa for offscreen
# rendering, RocksDB, OpenCV core/imgproc/imgcodecs, GMP/MPFR (CGAL), assimp.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libgrpc++1.51 libprotobuf32 libosmesa6 librocksdb7.8 \
      libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 \
      libgmp10 libmpfr6 libassimp5 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --user-group --home-dir /var/lib/lightbone lightbone \
 && mkdir -p /var/lib/lightbone/shard \
 && chown -R lightbone:lightbone /var/lib/lightbone
COPY --from=build /src/build/bin/lightbone* /usr/local/bin/
# llvmpipe needs no disk cache, and the root filesystem may be read only (k8s).
ENV MESA_SHADER_CACHE_DISABLE=true
USER 10001:10001
WORKDIR /var/lib/lightbone
# gateway 50051, descriptor 50052, shard 50053, shape 50151, reconstruct 50152 (the binaries' defaults, bound on all
# interfaces by the --addr given in docker-compose.yml / deploy/k8s).
EXPOSE 50051 50052 50053 50151 50152
# No ENTRYPOINT: the command names the binary, e.g. `lightbone-shard --addr=0.0.0.0:50053
# --data_dir=/var/lib/lightbone/shard`. The servers handle SIGTERM themselves (graceful
# drain), so they run as PID 1 without an init.
CMD ["lightbone", "--help"]
