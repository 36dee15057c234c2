# Workers: scale with `kubectl scale deployment garmentfarm-worker --replicas=N`. They keep polling after the
# run is complete (--keep-running), so the Deployment does not restart them in a loop; delete it when done.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: garmentfarm-worker
  labels:
    app.kubernetes.io/name: garmentfarm
    app.kubernetes.io/component: worker
spec:
  replicas: 4
  selector:
    matchLabels:
      app.kubernetes.io/name: garmentfarm
      app.kubernetes.io/component: worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: garmentfarm
        app.kubernetes.io/component: worker
    spec:
      # Longer than one heartbeat period (a third of lease_seconds, 20 s by default) plus an upload, so a
      # stopping worker can give its leases back (or finish them with --on-term finish).
      terminationGracePeriodSeconds: 120
      # fsGroup: the token's secret volume is mounted root:10001, readable by the group (0440 below); with no
      # fsGroup and 0400 the worker (uid 10001) could not read its own token.
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        fsGroup: 10001
      containers:
        - name: worker
          image: garmentfarm:latest
          args:
            - --log-format
            - json
            - worker
            - --coordinator
            - http://garmentfarm-coordinator:50051
            - --token-file
            - /etc/garmentfarm-token/token
            - --jobs
            - "4"
            - --scratch
            - /scratch
            - --keep-running
          env:
            - name: GARMENTFARM_WORKER_ID
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
          resources:
            requests:
              cpu: "4"
              memory: 4Gi
            limits:
              cpu: "4"
              memory: 8Gi
          volumeMounts:
            - name: scratch
              mountPath: /scratch
            - name: token
              mountPath: /etc/garmentfarm-token
              readOnly: true
      volumes:
        - name: scratch
          emptyDir:
            sizeLimit: 20Gi
        - name: token
          secret:
            secretName: garmentfarm-token
            defaultMode: 0440
