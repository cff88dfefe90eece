# docker compose -f deploy/compose.yaml up -d --build
# One seamnav-server with its SQLite database on a named volume. The image's
# HEALTHCHECK is repeated here so that `docker compose ps` shows the state and
# other services can wait for `service_healthy`.
name: seamnav

services:
  seamnav:
    image: seamnav:latest
    build:
      context: ..
      dockerfile: Dockerfile
    restart: unless-stopped
    ports:
      - "50051:50051"
    volumes:
      - seamnav-data:/var/lib/seamnav
    environment:
      OMP_THREAD_LIMIT: "1"
    # The image's ENTRYPOINT is seamnav-server; these are its flags.
    # The first admin key is made in the volume on first start:
    #   docker compose exec seamnav cat /var/lib/seamnav/admin.key
    command: ["--listen", "0.0.0.0:50051", "--db", "/var/lib/seamnav/seamnav.db",
              "--admin-key-file", "/var/lib/seamnav/admin.key",
              # plaintext: put TLS in front, or mount certificates and use
              # --tls-cert FILE --tls-key FILE instead
              "--allow-insecure"]
    healthcheck:
      test: ["CMD", "seamnav", "health", "--server", "127.0.0.1:50051"]
      interval: 30s
      timeout: 5s
      start_period: 20s
      retries: 3
    # SIGTERM: NOT_SERVING, in-flight calls drain (--shutdown-grace-ms,
    # 5 s by default), device state is saved; then Docker's SIGKILL.
    stop_signal: SIGTERM
    stop_grace_period: 30s
    read_only: true
    tmpfs:
      - /tmp
    security_opt:
      - no-new-privileges:true
    cap_drop:
      - ALL

volumes:
  seamnav-data:
