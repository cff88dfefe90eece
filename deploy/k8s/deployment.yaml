# seamnav-server. SQLite allows one writer: exactly one replica, and the old
# pod must be gone before the new one opens the database (strategy Recreate;
# a RollingUpdate would run two pods on one ReadWriteOnce volume).
# Probes: Kubernetes' native gRPC probe (>= 1.24) calls
# grpc.health.v1.Health/Check, which the server answers SERVING until SIGTERM.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: seamnav
  labels:
    app.kubernetes.io/name: seamnav
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: seamnav
  template:
    metadata:
      labels:
        app.kubernetes.io/name: seamnav
    spec:
      # SIGTERM -> NOT_SERVING -> drain (--shutdown-grace-ms) -> exit.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: seamnav
          image: seamnav:latest
          imagePullPolicy: IfNotPresent
          # The first admin key is made on the volume on first start
          # (kubectl exec ... -- cat /var/lib/seamnav/admin.key).
          args: ["--listen", "0.0.0.0:50051", "--db", "/var/lib/seamnav/seamnav.db",
                 "--admin-key-file", "/var/lib/seamnav/admin.key",
                 # TLS at the ingress; or mount a Secret and use --tls-cert/--tls-key
                 "--allow-insecure"]
          env:
            - name: OMP_THREAD_LIMIT
              value: "1"
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50051
            initialDelaySeconds: 10
            periodSeconds: 20
            timeoutSeconds: 5
            failureThreshold: 3
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 2
            failureThreshold: 60
          resources:
            requests:
              cpu: 500m
              memory: 256Mi
            limits:
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /var/lib/seamnav
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: seamnav-data
        - name: tmp
          emptyDir: {}
