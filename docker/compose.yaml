# FRAME with Docker Compose:  docker compose -f docker/compose.yaml up -d --build
# Optional API key for the writing routes: FRAME_API_KEY=secret docker compose -f docker/compose.yaml up -d
# Replicas on a shared PostgreSQL store (profile "replicas": postgres, 2 api + 2 worker replicas):
#   docker compose -f docker/compose.yaml --profile replicas up -d --build postgres frame-api frame-worker
# api replicas on host ports 8081-8082 (put a load balancer in front); FRAME_PG_PASSWORD sets the password.
name: frame
services:
  frame:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      args:
        RUN_TESTS: "0"
    image: frame:latest
    ports:
      - "8080:8080"
    volumes:
      - frame-data:/data
    environment:
      FRAME_DB: /data/frame.db
      FRAME_HOST: 0.0.0.0
      FRAME_PORT: "8080"
      FRAME_WEB: /app/web
      FRAME_OPENAPI: /app/api/openapi.json
      # Empty (the default) leaves writes open; set it to require Authorization: Bearer <key>.
      FRAME_API_KEY: ${FRAME_API_KEY:-}
    restart: unless-stopped
    # Time to finish in-flight requests and checkpoint running jobs on SIGTERM.
    stop_grace_period: 60s

  # ---- profile "replicas": one PostgreSQL store shared by every replica ----
  postgres:
    profiles: [replicas]
    image: postgres:15-bookworm
    environment:
      POSTGRES_USER: frame
      POSTGRES_PASSWORD: ${FRAME_PG_PASSWORD:-frame}
      POSTGRES_DB: frame
    volumes:
      - frame-pg-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U frame -d frame"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped
  frame-api:
    profiles: [replicas]
    image: frame:latest
    build:
      context: ..
      dockerfile: docker/Dockerfile
      args:
        RUN_TESTS: "0"
    deploy:
      replicas: 2
    ports:
      - "8081-8082:8080"
    environment: &replica-env
      FRAME_ROLE: api
      FRAME_DB: postgresql://frame:${FRAME_PG_PASSWORD:-frame}@postgres:5432/frame
      FRAME_HOST: 0.0.0.0
      FRAME_PORT: "8080"
      FRAME_WEB: /app/web
      FRAME_OPENAPI: /app/api/openapi.json
      FRAME_API_KEY: ${FRAME_API_KEY:-}
      # replicas starting together must not each seed the demo models
      FRAME_SEED: "0"
    depends_on:
      postgres:
        condition: service_healthy
    healthcheck: &replica-health
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8080/ready"]
      interval: 10s
      timeout: 3s
      retries: 3
      start_period: 10s
    restart: unless-stopped
    stop_grace_period: 60s
  frame-worker:
    profiles: [replicas]
    image: frame:latest
    deploy:
      replicas: 2
    environment:
      <<: *replica-env
      FRAME_ROLE: worker
    depends_on:
      postgres:
        condition: service_healthy
      frame-api:
        condition: service_started
    healthcheck: *replica-health
    restart: unless-stopped
    # a worker checkpoints its running jobs on SIGTERM; another takes them up after the lease
    stop_grace_period: 60s
volumes:
  frame-data:
  frame-pg-data:
