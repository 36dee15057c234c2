# The bearer token every farm call carries. Replace the value (e.g. `openssl rand -hex 24`) or create it with
#   kubectl create secret generic garmentfarm-token --from-literal=token=$(openssl rand -hex 24)
apiVersion: v1
kind: Secret
metadata:
  name: garmentfarm-token
  labels:
    app.kubernetes.io/name: garmentfarm
type: Opaque
stringData:
  token: "replace-me-with-a-long-random-token"
