# The PostgreSQL URL (an existing database; the first replica creates the
# tables) and the default tenant's first admin key. Make your own, e.g.
#   kubectl create secret generic seamnav-db \
#     --from-literal=url='postgresql://seamnav:PASSWORD@db.example.internal:5432/seamnav?sslmode=require' \
#     --from-literal=admin-key="snk_$(openssl rand -hex 8)_$(openssl rand -hex 32)"
# rather than applying this file with its placeholders.
apiVersion: v1
kind: Secret
metadata:
  name: seamnav-db
  labels:
    app.kubernetes.io/name: seamnav
type: Opaque
stringData:
  url: postgresql://seamnav:CHANGE-ME@postgres.example.internal:5432/seamnav
  admin-key: snk_0000000000000000_0000000000000000000000000000000000000000000000000000000000000000
