# syntax=docker/dockerfile:1
# seamnav container: docker build -t seamnav .
#   docker run -p 50051:50051 -v seamnav-data:/var/lib/seamnav seamnav
# Build stage: everything happens in scripts/image-build (CI builds this image
# with scripts/image-check). Runtime stage: debian:12-slim with the packages of
# deploy/runtime-packages.txt, the two binaries and a non-root user.

FROM debian:12 AS build
ARG DEBIAN_FRONTEND=noninteractive
WORKDIR /src
# Build packages first, in their own layer: it is only rebuilt when the
# bootstrap script changes, not on every source edit. The apt lists stay:
# image-build's runtime-library check reads them (this stage is discarded).
COPY scripts/bootstrap scripts/bootstrap
RUN scripts/bootstrap --deps
COPY . .
RUN JOBS="$(nproc)" scripts/image-build /out

FROM debian:12-slim
ARG DEBIAN_FRONTEND=noninteractive
COPY deploy/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update \
 && sed -e 's/#.*//' -e '/^[[:space:]]*$/d' /tmp/runtime-packages.txt \
    | xargs -r apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt
# A fixed numeric id, so that Kubernetes' runAsNonRoot can verify it and
# volume permissions are predictable.
RUN groupadd --system --gid 10001 seamnav \
 && useradd --system --uid 10001 --gid seamnav --home-dir /var/lib/seamnav \
      --no-create-home --shell /usr/sbin/nologin seamnav \
 && install -d -o seamnav -g seamnav -m 0750 /var/lib/seamnav
COPY --from=build /out/ /
# Tesseract parallelises with OpenMP; the server already runs several OCR
# engines side by side (see server/ocr/door_ocr.h).
ENV OMP_THREAD_LIMIT=1
USER 10001:10001
WORKDIR /var/lib/seamnav
VOLUME /var/lib/seamnav
EXPOSE 50051
# `seamnav health` calls grpc.health.v1.Health/Check; exit 0 when SERVING.
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
  CMD ["seamnav", "health", "--server", "127.0.0.1:50051"]
# seamnav-server handles SIGTERM itself (NOT_SERVING, drain, shutdown), so it
# can run as PID 1 without an init.
STOPSIGNAL SIGTERM
ENTRYPOINT ["seamnav-server"]
# Plaintext on 0.0.0.0 for a TLS-terminating proxy or ingress in front; to
# serve TLS itself, mount the files and replace --allow-insecure with
# --tls-cert /certs/tls.crt --tls-key /certs/tls.key.
CMD ["--listen", "0.0.0.0:50051", "--db", "/var/lib/seamnav/seamnav.db", "--admin-key-file", "/var/lib/seamnav/admin.key", "--allow-insecure"]
