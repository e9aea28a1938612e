# The shape service: stateless, CPU-bound (RBF implicit surfaces, skeletons, curvature).
# Long requests (skeletons of large meshes) take seconds of CPU: scale replicas with the load.
apiVersion: v1
kind: Service
metadata:
  name: lightbone-shape
  labels:
    app.kubernetes.io/name: lightbone-shape
spec:
  selector:
    app.kubernetes.io/name: lightbone-shape
  ports:
    - name: grpc
      port: 50151
      targetPort: grpc
      appProtocol: grpc
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lightbone-shape
  labels:
    app.kubernetes.io/name: lightbone-shape
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: lightbone-shape
  template:
    metadata:
      labels:
        app.kubernetes.io/name: lightbone-shape
    spec:
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: shape
          image: lightbone
          imagePullPolicy: IfNotPresent
          command: ["lightbone-shape", "--addr=0.0.0.0:50151", "--grace_ms=50000"]
          ports:
            - name: grpc
              containerPort: 50151
          readinessProbe:
            grpc:
              port: 50151
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50151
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
