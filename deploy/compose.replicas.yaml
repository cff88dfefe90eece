# docker compose -f deploy/compose.replicas.yaml up -d --build
# Two seamnav-server replicas on one PostgreSQL. Either replica serves any
# session (leases in the database, storage/store.h "Leases"); clients name
# both and balance over them, e.g.
#   seamnav failover --target ipv4:127.0.0.1:50051,127.0.0.1:50052 --walks 20
# (gRPC's round_robin policy), or put an HTTP/2 load balancer in front.
# Needs SEAMNAV_ADMIN_KEY and POSTGRES_PASSWORD in the environment or in
# deploy/.env, e.g.
#   printf 'SEAMNAV_ADMIN_KEY=snk_%s_%s\nPOSTGRES_PASSWORD=%s\n' \
#     "$(openssl rand -hex 8)" "$(openssl rand -hex 32)" "$(openssl rand -hex 16)" > deploy/.env
name: seamnav-replicas

x-seamnav: &seamnav
  image: seamnav:latest
  restart: unless-stopped
  environment: &seamnav-env
    OMP_THREAD_LIMIT: "1"
    SEAMNAV_ADMIN_KEY: ${SEAMNAV_ADMIN_KEY:?set SEAMNAV_ADMIN_KEY (see the top of this file)}
  healthcheck:
    test: ["CMD", "seamnav", "health", "--server", "127.0.0.1:50051"]
    interval: 30s
    timeout: 5s
    start_period: 20s
    retries: 3
  # SIGTERM: NOT_SERVING, streams ended and leases freed at once (clients
  # resume on the other replica), in-flight calls drain; then SIGKILL.
  stop_signal: SIGTERM
  stop_grace_period: 30s
  read_only: true
  tmpfs:
    - /tmp
  security_opt:
    - no-new-privileges:true
  cap_drop:
    - ALL

services:
  postgres:
    image: postgres:15
    restart: unless-stopped
    environment:
      POSTGRES_USER: seamnav
      POSTGRES_DB: seamnav
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD (see the top of this file)}
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "seamnav", "-d", "seamnav"]
      interval: 5s
      timeout: 3s
      retries: 20

  seamnav-1:
    <<: *seamnav
    build:
      context: ..
      dockerfile: Dockerfile
    ports:
      - "50051:50051"
    depends_on:
      postgres:
        condition: service_healthy
    command: ["--listen", "0.0.0.0:50051", "--replica-id", "seamnav-1",
              "--db", "postgresql://seamnav:${POSTGRES_PASSWORD}@postgres:5432/seamnav",
              "--max-connection-age-s", "1800", "--allow-insecure"]

  seamnav-2:
    <<: *seamnav
    ports:
      - "50052:50051"
    # After the first has migrated the schema and imported the demo map.
    depends_on:
      seamnav-1:
        condition: service_healthy
    command: ["--listen", "0.0.0.0:50051", "--replica-id", "seamnav-2",
              "--db", "postgresql://seamnav:${POSTGRES_PASSWORD}@postgres:5432/seamnav",
              "--max-connection-age-s", "1800", "--allow-insecure"]

volumes:
  postgres-data:
