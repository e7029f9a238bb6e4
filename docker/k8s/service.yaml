# The api replicas behind one address (workers get no traffic).
apiVersion: v1
kind: Service
metadata:
  name: frame
  labels:
    app.kubernetes.io/name: frame
spec:
  selector:
    app.kubernetes.io/name: frame
    app.kubernetes.io/component: api
  ports:
    - name: http
      port: 80
      targetPort: http
