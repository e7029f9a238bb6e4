# The frame-server flags shared by every replica, as FRAME_<FLAG> variables
# (frame-server --help lists them); FRAME_ROLE is set per Deployment.
apiVersion: v1
kind: ConfigMap
metadata:
  name: frame-config
  labels:
    app.kubernetes.io/name: frame
data:
  FRAME_HOST: "0.0.0.0"
  FRAME_PORT: "8080"
  FRAME_WEB: /app/web
  FRAME_OPENAPI: /app/api/openapi.json
  FRAME_JOB_LEASE: "30"
  FRAME_SHUTDOWN_GRACE: "20"
  # replicas starting together must not each seed the demo models
  FRAME_SEED: "0"
