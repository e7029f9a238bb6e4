#!/bin/sh
# test_k8s.sh — the deployment files lint clean: yamllint over docker/k8s and
# docker/compose.yaml, then tests/docker/k8s_check.py (apiVersion/kind pairs,
# selectors match labels, probes on /health and /ready that exist in
# api/openapi.json and name a declared port, Services reach api pods only,
# every FRAME_* variable is one frame-server --help lists, the compose
# profile "replicas": PostgreSQL with a health check, api and worker
# replicas waiting for it). Then the checker must reject broken copies (a
# selector that misses, a probe on a path the API lacks, a role that does not
# exist, a Service sending traffic to workers). No cluster needed. Run from
# the repository root.
set -u
BUILD=${FRAME_BUILD:-build}
K8S=docker/k8s COMPOSE=docker/compose.yaml
PY=/usr/bin/python3
fail=0
for t in yamllint "$PY"; do command -v "$t" >/dev/null 2>&1 || { echo "FAIL: needs $t (tools/packages.deb)"; exit 1; }; done
"$PY" -c 'import yaml' 2>/dev/null || { echo "FAIL: needs python3-yaml"; exit 1; }
[ -x "$BUILD/frame-server" ] || { echo "FAIL: $BUILD/frame-server not built"; exit 1; }
W=$(mktemp -d /tmp/frame-k8s-XXXXXX)
trap 'rm -rf "$W"' EXIT
"$BUILD/frame-server" --help | sed -n 's/.*(env \(FRAME_[A-Z_]*\),.*/\1/p' >"$W/env"

echo "check: yamllint ($(yamllint --version))"
cat >"$W/yamllint.yaml" <<'Y'
extends: default
rules:
  line-length: {max: 120}
  document-start: disable
  truthy: {check-keys: false}
  comments: {min-spaces-from-content: 1}
Y
if yamllint -s -c "$W/yamllint.yaml" "$K8S" "$COMPOSE"; then echo "  ok: no problems"; else echo "  FAIL: yamllint"; fail=1; fi

"$PY" tests/docker/k8s_check.py "$K8S" "$COMPOSE" api/openapi.json "$W/env" || fail=1

echo "check: broken copies are rejected"
mutant() { # description, file, sed expression
  rm -rf "$W/k8s"; cp -r "$K8S" "$W/k8s"; cp "$COMPOSE" "$W/compose.yaml"
  sed -i "$3" "$W/$2"
  if "$PY" tests/docker/k8s_check.py "$W/k8s" "$W/compose.yaml" api/openapi.json "$W/env" >"$W/out" 2>&1; then
    echo "  FAIL: not rejected: $1"; fail=1
  else
    echo "  ok: rejected: $1 ($(grep -m1 'FAIL' "$W/out" | sed 's/^ *FAIL: //'))"
  fi
}
mutant "a selector that misses the pod labels" k8s/api.yaml '/matchLabels:/,/component/ s/component: api/component: apx/'
mutant "a readiness probe on /readyz" k8s/worker.yaml 's|path: /ready|path: /readyz|'
mutant "FRAME_ROLE wroker" k8s/worker.yaml 's|value: worker|value: wroker|'
mutant "the Service selecting workers" k8s/service.yaml 's|component: api|component: worker|'
mutant "a ConfigMap key frame-server does not read" k8s/configmap.yaml 's|FRAME_JOB_LEASE:|FRAME_JOB_LEASES:|'
mutant "a probe on an undeclared port" k8s/api.yaml '0,/port: http/s//port: web/'
mutant "compose workers not waiting for postgres" compose.yaml 's|condition: service_healthy|condition: service_started|'

[ $fail = 0 ] && echo "PASS: docker/k8s, docker/compose.yaml profile replicas" || echo "FAIL: deployment files"
exit $fail
