# seamnav-server, N replicas on one PostgreSQL database (an external
# dependency: its URL is in the Secret seamnav-db, see secret.example.yaml).
# Any replica serves any session: a session is leased in the database to the
# replica driving it, with a fencing token (storage/store.h, "Leases"), so
# two replicas never write one session; a resume on another replica takes the
# lease once the old holder has let go (its stream ended, or it drained on
# SIGTERM) or its heartbeat expired (--lease-ms after it died), and rebuilds
# the session from its latest snapshot and the batches after it.
# Routing: plain round-robin over the Service endpoints is correct. Ring-hash
# on a session header (Envoy/Istio consistent hashing) would only save the
# occasional rebuild after a reconnect; correctness does not depend on it.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: seamnav
  labels:
    app.kubernetes.io/name: seamnav
spec:
  replicas: 3
  # Replicas may overlap: a new pod starts serving before an old one drains.
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  selector:
    matchLabels:
      app.kubernetes.io/name: seamnav
  template:
    metadata:
      labels:
        app.kubernetes.io/name: seamnav
    spec:
      # preStop (5 s, while the endpoint is removed) + the drain: SIGTERM ->
      # NOT_SERVING, every stream ended with UNAVAILABLE and every lease freed
      # at once (clients resume on another replica), in-flight calls get
      # --shutdown-grace-ms, device state is saved. Well inside 30 s.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: seamnav
      containers:
        - name: seamnav
          image: seamnav:latest
          imagePullPolicy: IfNotPresent
          # The replica id defaults to the pod name and the port, so a
          # restarted container takes its sessions back at once.
          args: ["--listen", "0.0.0.0:50051", "--db", "$(SEAMNAV_DB)",
                 "--lease-ms", "10000",
                 # long streams spread again over the replicas (a GOAWAY;
                 # clients resume, on any replica)
                 "--max-connection-age-s", "1800", "--max-connection-age-grace-s", "30",
                 # the demo campus only in a demo
                 "--no-demo-map",
                 # TLS at the ingress; or mount a Secret and use --tls-cert/--tls-key
                 "--allow-insecure"]
          env:
            - name: SEAMNAV_DB
              valueFrom:
                secretKeyRef:
                  name: seamnav-db
                  key: url
            # The default tenant's first admin key, the same for every replica.
            - name: SEAMNAV_ADMIN_KEY
              valueFrom:
                secretKeyRef:
                  name: seamnav-db
                  key: admin-key
            - name: OMP_THREAD_LIMIT
              value: "1"
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
          lifecycle:
            preStop:
              exec:
                command: ["sleep", "5"]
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
              cpu: "1"
              memory: 256Mi
            limits:
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir: {}
