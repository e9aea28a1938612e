# The reconstruction service: stateless, CPU- and memory-bound (scan registration, volumetric
# merging, simplification, progressive meshes).
apiVersion: v1
kind: Service
metadata:
  name: lightbone-reconstruct
  labels:
    app.kubernetes.io/name: lightbone-reconstruct
spec:
  selector:
    app.kubernetes.io/name: lightbone-reconstruct
  ports:
    - name: grpc
      port: 50152
      targetPort: grpc
      appProtocol: grpc
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lightbone-reconstruct
  labels:
    app.kubernetes.io/name: lightbone-reconstruct
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: lightbone-reconstruct
  template:
    metadata:
      labels:
        app.kubernetes.io/name: lightbone-reconstruct
    spec:
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: reconstruct
          image: lightbone
          imagePullPolicy: IfNotPresent
          command: ["lightbone-reconstruct", "--addr=0.0.0.0:50152", "--grace_ms=50000"]
          ports:
            - name: grpc
              containerPort: 50152
          readinessProbe:
            grpc:
              port: 50152
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50152
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 6
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              memory: 6Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir: {}
