# The descriptor service: stateless, CPU-bound (offscreen rendering + image features).
# Scale replicas with the ingest/search load.
apiVersion: v1
kind: Service
metadata:
  name: lightbone-descriptor
  labels:
    app.kubernetes.io/name: lightbone-descriptor
spec:
  selector:
    app.kubernetes.io/name: lightbone-descriptor
  ports:
    - name: grpc
      port: 50052
      targetPort: grpc
      appProtocol: grpc
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lightbone-descriptor
  labels:
    app.kubernetes.io/name: lightbone-descriptor
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: lightbone-descriptor
  template:
    metadata:
      labels:
        app.kubernetes.io/name: lightbone-descriptor
    spec:
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: descriptor
          image: lightbone
          imagePullPolicy: IfNotPresent
          command: ["lightbone-descriptor", "--addr=0.0.0.0:50052", "--grace_ms=20000"]
          ports:
            - name: grpc
              containerPort: 50052
          readinessProbe:
            grpc:
              port: 50052
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50052
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 6
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir: {}
