# FRAME on Kubernetes: kubectl apply -k docker/k8s
# api replicas (HTTP) and worker replicas (identification jobs) on one PostgreSQL store.
# postgres.yaml is a single-instance StatefulSet for trying it out; to use an existing
# database, drop it from this list and put its URI into the frame-db Secret (README.md).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - configmap.yaml
  - secret.yaml
  - api.yaml
  - worker.yaml
  - service.yaml
  - postgres.yaml
