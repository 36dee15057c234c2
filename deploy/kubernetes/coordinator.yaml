# The coordinator: one replica (it is the run's source of truth; sled allows one process per database), the
# dataset and its database on a PersistentVolumeClaim, a Service for the workers, probes through the gRPC
# health service (which needs no token).
apiVersion: v1
kind: Service
metadata:
  name: garmentfarm-coordinator
  labels:
    app.kubernetes.io/name: garmentfarm
    app.kubernetes.io/component: coordinator
spec:
  selector:
    app.kubernetes.io/name: garmentfarm
    app.kubernetes.io/component: coordinator
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: garmentfarm-coordinator
  labels:
    app.kubernetes.io/name: garmentfarm
    app.kubernetes.io/component: coordinator
spec:
  replicas: 1
  serviceName: garmentfarm-coordinator
  selector:
    matchLabels:
      app.kubernetes.io/name: garmentfarm
      app.kubernetes.io/component: coordinator
  template:
    metadata:
      labels:
        app.kubernetes.io/name: garmentfarm
        app.kubernetes.io/component: coordinator
    spec:
      # SIGTERM: stop serving, commit, write dataset_properties.json (a few seconds).
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        fsGroup: 10001
      containers:
        - name: coordinator
          image: garmentfarm:latest
          args:
            - --log-format
            - json
            - coordinator
            - --config
            - /etc/garmentfarm/dataset.json
            - --data
            - /data/dataset
            - --listen
            - 0.0.0.0:50051
            - --token-file
            - /etc/garmentfarm-token/token
          ports:
            - name: grpc
              containerPort: 50051
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
          livenessProbe:
            grpc:
              port: 50051
            initialDelaySeconds: 30
            periodSeconds: 20
            failureThreshold: 6
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              memory: 16Gi
          volumeMounts:
            - name: data
              mountPath: /data
            - name: config
              mountPath: /etc/garmentfarm
              readOnly: true
            - name: token
              mountPath: /etc/garmentfarm-token
              readOnly: true
      volumes:
        - name: config
          configMap:
            name: garmentfarm-config
        - name: token
          secret:
            secretName: garmentfarm-token
            defaultMode: 0440
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 500Gi
