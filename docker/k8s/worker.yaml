# worker replicas: claim jobs from the shared store (FOR UPDATE SKIP LOCKED, leases);
# serve only /health and /ready. On SIGTERM a worker checkpoints and releases its
# jobs; a replica that dies is taken over by another after FRAME_JOB_LEASE seconds.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: frame-worker
  labels:
    app.kubernetes.io/name: frame
    app.kubernetes.io/component: worker
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: frame
      app.kubernetes.io/component: worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: frame
        app.kubernetes.io/component: worker
    spec:
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: frame
          image: frame:latest
          imagePullPolicy: IfNotPresent
          env:
            - name: FRAME_ROLE
              value: worker
            - name: FRAME_WORKERS
              value: "2"
          envFrom:
            - configMapRef:
                name: frame-config
            - secretRef:
                name: frame-db
          ports:
            - name: http
              containerPort: 8080
          readinessProbe:
            httpGet:
              path: /ready
              port: http
            periodSeconds: 10
          livenessProbe:
            httpGet:
              path: /health
              port: http
            initialDelaySeconds: 10
            periodSeconds: 20
          resources:
            requests:
              cpu: "2"
              memory: 512Mi
            limits:
              memory: 4Gi
