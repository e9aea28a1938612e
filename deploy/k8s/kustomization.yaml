# Lightbone on Kubernetes: `kubectl apply -k deploy/k8s` (kubectl >= 1.27 for gRPC probes).
# Change the image with `kustomize edit set image lightbone=<registry>/lightbone:<tag>`.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/part-of: lightbone
resources:
  - descriptor.yaml
  - shard.yaml
  - gateway.yaml
  - shape.yaml
  - reconstruct.yaml
images:
  - name: lightbone
    newTag: 0.1.0
