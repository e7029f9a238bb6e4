#!/usr/bin/env python3
"""k8s_check.py — a schema check of FRAME's deployment files of our own (no
kubeconform or cluster offline): docker/k8s/*.yaml and the "replicas" profile
of docker/compose.yaml, against what frame-server really offers.

usage: k8s_check.py K8S_DIR COMPOSE_FILE OPENAPI_JSON ENV_NAMES_FILE

ENV_NAMES_FILE holds the FRAME_* variables frame-server reads (from its
--help). Prints "ok:" / "FAIL:" lines; exit status 1 when anything failed.
"""
import json
import os
import re
import sys

import yaml

KINDS = {
    ("v1", "ConfigMap"), ("v1", "Secret"), ("v1", "Service"),
    ("apps/v1", "Deployment"), ("apps/v1", "StatefulSet"),
}
DNS1123 = re.compile(r"^[a-z0-9]([-a-z0-9]*[a-z0-9])?$")
ROLES = {"api", "worker", "all"}
failures = 0


def ok(msg):
    print("  ok: " + msg)


def bad(msg):
    global failures
    failures += 1
    print("  FAIL: " + msg)


def load_all(path):
    with open(path, encoding="utf-8") as f:
        return [d for d in yaml.safe_load_all(f) if d is not None]


def pod_env(spec):
    """FRAME_ROLE and the other literal env of a pod's containers."""
    env = {}
    for c in spec.get("containers", []):
        for e in c.get("env", []) or []:
            env[e.get("name")] = e.get("value")
    return env


def check_k8s(k8s_dir, paths, env_names):
    kust = os.path.join(k8s_dir, "kustomization.yaml")
    if not os.path.exists(kust):
        bad("no kustomization.yaml")
        return
    k = load_all(kust)[0]
    if (k.get("apiVersion"), k.get("kind")) != ("kustomize.config.k8s.io/v1beta1", "Kustomization"):
        bad("kustomization.yaml: apiVersion/kind")
    resources = k.get("resources", [])
    files = sorted(f for f in os.listdir(k8s_dir) if f.endswith(".yaml") and f != "kustomization.yaml")
    missing = [r for r in resources if not os.path.exists(os.path.join(k8s_dir, r))]
    unlisted = [f for f in files if f not in resources]
    if missing or unlisted:
        bad(f"kustomization resources: missing {missing}, not listed {unlisted}")
    else:
        ok(f"kustomization lists the {len(resources)} manifests")

    docs = []
    for r in resources:
        for d in load_all(os.path.join(k8s_dir, r)):
            docs.append((r, d))
    byname = {}
    for r, d in docs:
        kind, api = d.get("kind"), d.get("apiVersion")
        name = (d.get("metadata") or {}).get("name", "")
        if (api, kind) not in KINDS:
            bad(f"{r}: unknown apiVersion/kind {api}/{kind}")
        if not DNS1123.match(name or ""):
            bad(f"{r}: {kind} metadata.name {name!r} is not a DNS-1123 label")
        if (kind, name) in byname:
            bad(f"{r}: {kind} {name} defined twice")
        byname[(kind, name)] = d
    ok(f"{len(docs)} objects, apiVersion/kind pairs known, names valid and unique")

    def known_env(keys, where):
        unknown = [x for x in keys if x.startswith("FRAME_") and x not in env_names]
        if unknown:
            bad(f"{where}: {unknown} are not variables frame-server reads")
        return not unknown

    for (kind, name), d in byname.items():
        if kind in ("ConfigMap", "Secret"):
            data = dict(d.get("data") or {}, **(d.get("stringData") or {}))
            if known_env(data.keys(), f"{kind} {name}"):
                ok(f"{kind} {name}: every FRAME_* key is a frame-server flag")
            if kind == "ConfigMap" and any(not isinstance(v, str) for v in data.values()):
                bad(f"ConfigMap {name}: values must be strings (quote numbers)")

    workloads = {n: d for (k_, n), d in byname.items() if k_ in ("Deployment", "StatefulSet")}
    roles = {}
    for name, d in workloads.items():
        spec = d.get("spec") or {}
        sel = (spec.get("selector") or {}).get("matchLabels") or {}
        tmpl = spec.get("template") or {}
        labels = (tmpl.get("metadata") or {}).get("labels") or {}
        pod = tmpl.get("spec") or {}
        if not sel:
            bad(f"{name}: no spec.selector.matchLabels")
        elif any(labels.get(key) != v for key, v in sel.items()):
            bad(f"{name}: selector {sel} does not match the pod labels {labels}")
        else:
            ok(f"{name}: selector matches the pod template's labels")
        containers = pod.get("containers") or []
        if not containers or any(not c.get("name") or not c.get("image") for c in containers):
            bad(f"{name}: every container needs a name and an image")
        for c in containers:
            ports = {p.get("name"): p.get("containerPort") for p in c.get("ports") or []}
            for ref in c.get("envFrom") or []:
                for kind, key in (("ConfigMap", "configMapRef"), ("Secret", "secretRef")):
                    if key in ref and (kind, ref[key].get("name")) not in byname:
                        bad(f"{name}: envFrom {kind} {ref[key].get('name')} is not defined")
            known_env([e.get("name", "") for e in c.get("env") or []], f"{name} env")
            for probe in ("readinessProbe", "livenessProbe"):
                p = c.get(probe)
                if not p:
                    bad(f"{name}/{c.get('name')}: no {probe}")
                    continue
                http = p.get("httpGet")
                if http is None:
                    if "exec" not in p and "tcpSocket" not in p:
                        bad(f"{name}: {probe} has no handler")
                    continue
                port = http.get("port")
                if not (port in ports or port in ports.values()):
                    bad(f"{name}: {probe} port {port} is not a containerPort ({ports})")
                if http.get("path") not in paths:
                    bad(f"{name}: {probe} path {http.get('path')} is not in the API")
        env = pod_env(pod)
        if any(str(c.get("image", "")).startswith("frame") for c in containers):
            role = env.get("FRAME_ROLE", "all")
            if role not in ROLES:
                bad(f"{name}: FRAME_ROLE {role!r} is not api, worker or all")
            roles[name] = role
            c = containers[0] if containers else {}
            rp = ((c.get("readinessProbe") or {}).get("httpGet") or {}).get("path")
            lp = ((c.get("livenessProbe") or {}).get("httpGet") or {}).get("path")
            if (rp, lp) == ("/ready", "/health"):
                ok(f"{name} (role {role}): readiness /ready, liveness /health")
            else:
                bad(f"{name}: probes {rp}, {lp}; want readiness /ready and liveness /health")
        if d.get("kind") == "StatefulSet":
            svc = byname.get(("Service", spec.get("serviceName")))
            if not svc or (svc.get("spec") or {}).get("clusterIP") != "None":
                bad(f"{name}: serviceName {spec.get('serviceName')} is not a headless Service")
            else:
                ok(f"StatefulSet {name}: headless Service {spec.get('serviceName')}")
    if "api" in roles.values() and "worker" in roles.values():
        ok("a Deployment of api replicas and one of workers")
    else:
        bad(f"want an api and a worker Deployment, roles are {roles}")

    for (kind, name), d in byname.items():
        if kind != "Service":
            continue
        sel = (d.get("spec") or {}).get("selector") or {}
        hits = [n for n, w in workloads.items()
                if all(((w["spec"]["template"].get("metadata") or {}).get("labels") or {}).get(k_) == v
                       for k_, v in sel.items())]
        if not sel or not hits:
            bad(f"Service {name}: selector {sel} matches no pods")
            continue
        for p in d["spec"].get("ports") or []:
            tp = p.get("targetPort", p.get("port"))
            for n in hits:
                cports = [q for c in workloads[n]["spec"]["template"]["spec"]["containers"] for q in c.get("ports") or []]
                if not any(tp in (q.get("name"), q.get("containerPort")) for q in cports):
                    bad(f"Service {name}: targetPort {tp} is no port of {n}")
        if any(roles.get(n) == "worker" for n in hits):
            bad(f"Service {name} sends traffic to worker pods ({hits}), which serve only /health and /ready")
        else:
            ok(f"Service {name} selects {hits}, ports consistent")


def check_compose(path, paths, env_names):
    with open(path, encoding="utf-8") as f:
        doc = yaml.safe_load(f)
    services = doc.get("services") or {}
    rep = {n: s for n, s in services.items() if "replicas" in (s.get("profiles") or [])}
    if not rep:
        bad("compose: no services in profile replicas")
        return
    pg = [n for n, s in rep.items() if str(s.get("image", "")).startswith("postgres:")]
    if len(pg) != 1:
        bad(f"compose: profile replicas needs one postgres service, has {pg}")
        return
    pg = pg[0]
    if not (rep[pg].get("healthcheck") or {}).get("test"):
        bad(f"compose: {pg} has no health check")
    roles = {}
    for n, s in rep.items():
        if n == pg:
            continue
        env = s.get("environment") or {}
        if isinstance(env, list):
            env = dict(e.split("=", 1) for e in env)
        role = env.get("FRAME_ROLE", "all")
        roles[n] = role
        if role not in ROLES:
            bad(f"compose {n}: FRAME_ROLE {role!r}")
        unknown = [k_ for k_ in env if k_.startswith("FRAME_") and k_ not in env_names]
        if unknown:
            bad(f"compose {n}: {unknown} are not variables frame-server reads")
        m = re.match(r"^postgresql://[^@/]*@([^:/]+)(:\d+)?/", str(env.get("FRAME_DB", "")))
        if not m or m.group(1) != pg:
            bad(f"compose {n}: FRAME_DB {env.get('FRAME_DB')} does not name the {pg} service")
        cond = ((s.get("depends_on") or {}).get(pg) or {}).get("condition")
        if cond != "service_healthy":
            bad(f"compose {n}: does not wait for {pg} to be healthy ({cond})")
        test = " ".join(map(str, (s.get("healthcheck") or {}).get("test") or []))
        hp = re.search(r"http://127\.0\.0\.1:8080(/[a-z]*)", test)
        if not hp or hp.group(1) not in paths:
            bad(f"compose {n}: health check {test!r} does not poll an API path")
        if int((s.get("deploy") or {}).get("replicas", 1)) < 2:
            bad(f"compose {n}: fewer than 2 replicas")
        if env.get("FRAME_SEED") != "0":
            bad(f"compose {n}: replicas must not seed the demo models (FRAME_SEED 0)")
        ok(f"compose {n}: role {role}, FRAME_DB on {pg}, waits for it, health {hp.group(1) if hp else '?'}, "
           f"{(s.get('deploy') or {}).get('replicas', 1)} replicas")
    if sorted(set(roles.values())) != ["api", "worker"]:
        bad(f"compose: want api and worker replicas, have {roles}")


def main():
    k8s_dir, compose, openapi, envfile = sys.argv[1:5]
    with open(openapi, encoding="utf-8") as f:
        paths = set(json.load(f)["paths"])
    with open(envfile, encoding="utf-8") as f:
        env_names = set(f.read().split())
    if not {"/health", "/ready"} <= paths:
        bad("the API has no /health or /ready")
    print(f"check: {k8s_dir} ({len(env_names)} FRAME_* variables, {len(paths)} API paths)")
    check_k8s(k8s_dir, paths, env_names)
    print(f"check: {compose}, profile replicas")
    check_compose(compose, paths, env_names)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
