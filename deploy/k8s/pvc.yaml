# The SQLite database. ReadWriteOnce: one node, one writer.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: seamnav-data
  labels:
    app.kubernetes.io/name: seamnav
spec:
  accessModes:
    - ReadWriteOnce
  resources:
    requests:
      storage: 5Gi
