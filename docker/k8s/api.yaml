# api replicas: serve HTTP (the API and the web UI), run no job workers.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: frame-api
  labels:
    app.kubernetes.io/name: frame
    app.kubernetes.io/component: api
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: frame
      app.kubernetes.io/component: api
  template:
    metadata:
      labels:
        app.kubernetes.io/name: frame
        app.kubernetes.io/component: api
    spec:
      terminationGracePeriodSeconds: 30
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
              value: api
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
            periodSeconds: 5
            failureThreshold: 3
          livenessProbe:
            httpGet:
              path: /health
              port: http
            initialDelaySeconds: 10
            periodSeconds: 10
          resources:
            requests:
              cpu: 500m
              memory: 256Mi
            limits:
              memory: 2Gi
