# syntax=docker/dockerfile:1
# FRAME — multi-stage image. Build from the repository root:
#   docker build -f docker/Dockerfile -t frame .
#   docker build -f docker/Dockerfile --build-arg RUN_TESTS=1 -t frame .   # also `make test`, as CI does
# See docker/README.md.

# ---- build: the same make targets as CI (.ci/run runs `make test`) ----------
FROM debian:bookworm-slim AS build
ARG RUN_TESTS=0
# The browser tests need chromium; off unless asked for (FRAME_BROWSER_TESTS=1).
ARG FRAME_BROWSER_TESTS=0
ENV DEBIAN_FRONTEND=noninteractive \
    FRAME_BROWSER_TESTS=${FRAME_BROWSER_TESTS}
# The Debian packages of tools/install-deps.sh: its one list, tools/packages.deb.
COPY tools/packages.deb /tmp/packages.deb
RUN apt-get update \
 && apt-get install -y --no-install-recommends $(sed -n '/^[a-z0-9]/p' /tmp/packages.deb) \
 && rm -rf /var/lib/apt/lists/* /tmp/packages.deb
# Node.js for the pinned npm packages of tools/ and web/ (`make` runs npm ci):
# @redocly/cli 2.x needs Node >= 20.19, bookworm's nodejs is 18, so take the
# official build for bookworm (the version CI and the dev machines run).
COPY --from=node:20-bookworm-slim /usr/local/bin/node /usr/local/bin/node
COPY --from=node:20-bookworm-slim /usr/local/lib/node_modules /usr/local/lib/node_modules
RUN ln -s ../lib/node_modules/npm/bin/npm-cli.js /usr/local/bin/npm \
 && ln -s ../lib/node_modules/npm/bin/npx-cli.js /usr/local/bin/npx \
 && node --version && npm --version
WORKDIR /src
COPY . .
# Start clean whatever the build context held (no .dockerignore is assumed).
RUN rm -rf build var tools/node_modules web/node_modules \
 && make all \
 && make install PREFIX=/usr/local
# (make install also puts the effect plug-in headers and frame-effect.pc under
# /usr/local: this stage builds plug-ins, `make effect SRC=...`, docker/README.md)
RUN if [ "$RUN_TESTS" = 1 ]; then make test; fi
# The web UI as served: its files and its runtime npm packages (web/index.html
# maps modules to /node_modules/...), without the devDependencies.
RUN mkdir -p /out \
 && cp -a web /out/web \
 && if [ -f /out/web/package.json ]; then \
      cd /out/web && npm prune --omit=dev --no-audit --no-fund --loglevel=error; \
    fi

# ---- runtime: the two programs, the web UI, the OpenAPI document -------------
FROM debian:bookworm-slim
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      libmicrohttpd12 libjansson4 libsqlite3-0 libpq5 libcurl4 libgsl27 libfftw3-double3 \
      libqhull-r8.0 libnetcdf19 libsndfile1 ca-certificates curl \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 frame \
 && useradd --system --uid 10001 --gid frame --home-dir /app --no-create-home \
      --shell /usr/sbin/nologin frame \
 && mkdir -p /app/api /data /effects \
 && chown frame:frame /data
WORKDIR /app
COPY --from=build /src/build/frame-server /src/build/frame /app/
COPY --from=build /out/web /app/web
COPY --from=build /src/api/openapi.json /app/api/openapi.json
RUN ln -s /app/frame /usr/local/bin/frame
ENV FRAME_DB=/data/frame.db \
    FRAME_HOST=0.0.0.0 \
    FRAME_PORT=8080 \
    FRAME_WEB=/app/web \
    FRAME_OPENAPI=/app/api/openapi.json \
    FRAME_EFFECTS_DIR=/effects
# /effects: the operator's effect plug-ins (*.so), loaded at start-up; mount a
# folder over it (-v ./effects:/effects:ro). Empty: the built-in effects only.
VOLUME /data
EXPOSE 8080
USER frame
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/health || exit 1
# SIGTERM (docker stop): stop accepting, finish in-flight requests,
# checkpoint running jobs, exit 0.
STOPSIGNAL SIGTERM
CMD ["/app/frame-server"]
