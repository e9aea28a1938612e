# Shards: one StatefulSet pod per partition, each with its own volume (RocksDB). Pods get
# stable DNS names through the headless Service:
#   lightbone-shard-<i>.lightbone-shard.<namespace>.svc.cluster.local:50053
# The replica count is the number of partitions: it must equal the length of the
# gateway's --shards list (gateway.yaml), and must not change once models are stored
# (models are placed by a hash of their id over the shard count).
apiVersion: v1
kind: Service
metadata:
  name: lightbone-shard
  labels:
    app.kubernetes.io/name: lightbone-shard
spec:
  clusterIP: None
  # DNS records exist before a pod is ready, so the gateway resolves a restarting shard and
  # reconnects as soon as it serves (its own health check marks it up or down).
  publishNotReadyAddresses: true
  selector:
    app.kubernetes.io/name: lightbone-shard
  ports:
    - name: grpc
      port: 50053
      targetPort: grpc
      appProtocol: grpc
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: lightbone-shard
  labels:
    app.kubernetes.io/name: lightbone-shard
spec:
  serviceName: lightbone-shard
  replicas: 2
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: lightbone-shard
  template:
    metadata:
      labels:
        app.kubernetes.io/name: lightbone-shard
    spec:
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: shard
          image: lightbone
          imagePullPolicy: IfNotPresent
          command:
            - lightbone-shard
            - --addr=0.0.0.0:50053
            - --data_dir=/var/lib/lightbone/shard
            - --grace_ms=20000
          ports:
            - name: grpc
              containerPort: 50053
          # The in-memory index is rebuilt from RocksDB at start: give it time.
          startupProbe:
            grpc:
              port: 50053
            periodSeconds: 5
            failureThreshold: 60
          readinessProbe:
            grpc:
              port: 50053
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50053
            periodSeconds: 10
            failureThreshold: 6
          resources:
            requests:
              cpu: 500m
              memory: 512Mi
            limits:
              memory: 4Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
          volumeMounts:
            - name: data
              mountPath: /var/lib/lightbone/shard
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir: {}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 10Gi
