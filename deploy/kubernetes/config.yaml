# The dataset config (README, "Dataset config"). The coordinator reads it at /etc/garmentfarm/dataset.json.
apiVersion: v1
kind: ConfigMap
metadata:
  name: garmentfarm-config
  labels:
    app.kubernetes.io/name: garmentfarm
data:
  dataset.json: |
    {
      "name": "garments_k8s",
      "seed": 1,
      "templates": [{"builtin": "tee_basic", "count": 1000}, {"builtin": "skirt_flared", "count": 1000}],
      "stages": ["sample", "drape", "scan", "render"],
      "max_attempts": 5,
      "lease_seconds": 60
    }
