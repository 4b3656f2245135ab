# gridsim-server container: the gridsim-server and gridsim binaries on a slim Debian runtime, run
# as an unprivileged user (uid 10001), the IEEE 9-bus case embedded, a HEALTHCHECK through
# grpc.health.v1 (`gridsim health`), a graceful stop on SIGTERM (the server is PID 1 and handles it).
#
# Two routes to the binaries, one runtime stage (`runtime`, which both final stages extend):
#   * from source (the default target, `server`): the Rust toolchain image compiles them; for
#     machines that pull public images. From the repository root:
#       docker build -f docker/Dockerfile -t gridsim-server .
#   * prebuilt (`--target server-prebuilt`): binaries that cargo built on the host (the same Debian
#     release as the base: glibc and libgcc only) are copied from docker/bin/ in the context; for
#     machines without a registry, on the local base image (docker/base/build.sh):
#       docker/build.sh      (cargo build, docker/bin/, then this with --target server-prebuilt
#                             --build-arg BASE=gridsim/base:bookworm)
# The prebuilt stages come first: the classic builder (docker-compose 1.x, a client without
# buildx) builds every stage up to the target, so --target server-prebuilt never needs RUST_IMAGE.
#
# Run:                       docker run --rm -p 127.0.0.1:50051:50051 gridsim-server
# With the Texas 2000-bus case:  docker run --rm -p 127.0.0.1:50051:50051 -v /path/to/cases:/cases:ro \
#                              gridsim-server --case-dir /cases --shutdown-grace 5
ARG BASE=debian:bookworm-slim
ARG RUST_IMAGE=rust:1.95-slim-bookworm

FROM ${BASE} AS runtime
# No RUN: the base needs no passwd entry for the numeric user, and no package beyond libc6 and
# libgcc-s1 (what the binaries link: `ldd gridsim-server`), which every Debian image has.
USER 10001:10001
EXPOSE 50051
# Every 5 s (the first 5 s after the start); 3 failures in a row make the container unhealthy.
# Servers with TLS (--tls-cert) need their own check (`gridsim health` speaks plaintext gRPC).
HEALTHCHECK --interval=5s --timeout=5s --start-period=10s --retries=3 \
  CMD ["gridsim", "health", "--target", "127.0.0.1:50051", "--timeout", "4"]
# SIGTERM: health NOT_SERVING, in-flight calls finish within --shutdown-grace (5 s here, the
# CMD's: the server's own default is 10 s, which is `docker stop`'s and compose's whole stop
# timeout), exit 0. Arguments given to `docker run IMAGE ...` replace the CMD: keep
# --shutdown-grace 5 among them (or raise the stop timeout, --stop-timeout / stop_grace_period).
STOPSIGNAL SIGTERM
# Listening beyond loopback: add --tls-cert/--tls-key (mounted PEM files) and an auth token
# (GRIDSIM_AUTH_TOKEN) on untrusted networks.
ENTRYPOINT ["gridsim-server", "--listen", "0.0.0.0:50051"]
CMD ["--shutdown-grace", "5"]

FROM runtime AS server-prebuilt
# The whole folder: it always exists (docker/bin/.gitkeep), so that the classic builder, which
# builds this stage on its way to the default target, does not fail where nothing was built here.
COPY docker/bin/ /usr/local/bin/

FROM ${RUST_IMAGE} AS build
WORKDIR /src
# The proto is compiled by build.rs with protox (no protoc); rustls/ring need only the C
# toolchain the rust image already has.
COPY Cargo.toml Cargo.lock ./
COPY server server
COPY proto proto
COPY cases cases
COPY tests tests
ENV CARGO_PROFILE_RELEASE_DEBUG=0 CARGO_PROFILE_RELEASE_STRIP=symbols
RUN cargo build --release --locked --bin gridsim-server --bin gridsim \
 && cp target/release/gridsim-server target/release/gridsim /usr/local/bin/

FROM runtime AS server
COPY --from=build /usr/local/bin/gridsim-server /usr/local/bin/gridsim /usr/local/bin/
