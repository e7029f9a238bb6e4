# FRAME with Docker Compose:  docker compose -f docker/compose.yaml up -d --build
# Optional API key for the writing routes: FRAME_API_KEY=secret docker compose -f docker/compose.yaml up -d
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
volumes:
  frame-data:
