# The store's URI (it holds the password) and the optional API key. For an
# existing database put its URI here, e.g.
#   postgresql://frame:PASSWORD@db.example.internal:5432/frame?sslmode=require
apiVersion: v1
kind: Secret
metadata:
  name: frame-db
  labels:
    app.kubernetes.io/name: frame
type: Opaque
stringData:
  FRAME_DB: postgresql://frame:change-me@postgres:5432/frame
  FRAME_API_KEY: ""
