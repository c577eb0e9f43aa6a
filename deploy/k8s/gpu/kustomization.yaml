# The same deployment on NVIDIA GPUs: one GPU per pod, and the NVIDIA container toolkit
# injects the driver with its graphics (EGL) libraries. kubectl apply -k deploy/k8s/gpu
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - ..
patches:
  - path: deployment-patch.yaml
