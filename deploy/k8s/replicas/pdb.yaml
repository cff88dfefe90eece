# Voluntary disruptions (node drains, upgrades) take one replica at a time;
# its sessions move to the others at once (the drain frees their leases).
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: seamnav
  labels:
    app.kubernetes.io/name: seamnav
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: seamnav
