# The gateway: Lightbone's public API. Stateless, so it runs as a Deployment with several
# replicas behind a Service; put any gRPC-aware load balancer or Ingress in front of it.
# --shards lists the StatefulSet pods in order (index i = partition i): keep it in step
# with the StatefulSet's replicas (shard.yaml).
apiVersion: v1
kind: Service
metadata:
  name: lightbone-gateway
  labels:
    app.kubernetes.io/name: lightbone-gateway
spec:
  selector:
    app.kubernetes.io/name: lightbone-gateway
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: grpc
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lightbone-gateway
  labels:
    app.kubernetes.io/name: lightbone-gateway
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: lightbone-gateway
  template:
    metadata:
      labels:
        app.kubernetes.io/name: lightbone-gateway
    spec:
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: gateway
          image: lightbone
          imagePullPolicy: IfNotPresent
          command:
            - lightbone-gateway
            - --addr=0.0.0.0:50051
            - --descriptor=lightbone-descriptor:50052
            - --shards=lightbone-shard-0.lightbone-shard:50053,lightbone-shard-1.lightbone-shard:50053
            - --grace_ms=20000
          ports:
            - name: grpc
              containerPort: 50051
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50051
            initialDelaySeconds: 5
            periodSeconds: 10
            failureThreshold: 6
          resources:
            requests:
              cpu: 250m
              memory: 128Mi
            limits:
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir: {}
