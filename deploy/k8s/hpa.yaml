apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: haze
spec:
  scaleTargetRef: {apiVersion: apps/v1, kind: Deployment, name: haze}
  minReplicas: 2
  maxReplicas: 12
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
  behavior:
    # Scaling in moves volumes to other replicas (cold AFM caches): do it slowly.
    scaleDown:
      stabilizationWindowSeconds: 600
      policies:
        - {type: Pods, value: 1, periodSeconds: 120}
