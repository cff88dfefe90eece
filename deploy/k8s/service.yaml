# gRPC on 50051 inside the cluster. For access from outside use an Ingress or
# Gateway that speaks HTTP/2 (gRPC) to the backend, or type: LoadBalancer.
apiVersion: v1
kind: Service
metadata:
  name: seamnav
  labels:
    app.kubernetes.io/name: seamnav
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: seamnav
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
