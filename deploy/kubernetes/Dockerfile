# The image the manifests use: `docker build -f deploy/kubernetes/Dockerfile -t garmentfarm:latest .` from the
# repository root. Only the binary ships; templates are built into it.
FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release -p garmentfarm

FROM debian:bookworm-slim
COPY --from=build /src/target/release/garmentfarm /usr/local/bin/garmentfarm
USER 10001
ENTRYPOINT ["/usr/local/bin/garmentfarm"]
