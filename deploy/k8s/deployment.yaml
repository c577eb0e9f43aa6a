# Haze replicas on CPUs (Mesa llvmpipe through EGL's surfaceless platform). The store is one
# ReadWriteMany volume that every replica shares; gpu/ patches this for NVIDIA GPUs.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: haze
  labels: {app.kubernetes.io/name: haze}
spec:
  replicas: 3
  selector:
    matchLabels: {app.kubernetes.io/name: haze}
  template:
    metadata:
      labels: {app.kubernetes.io/name: haze}
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        fsGroup: 10001
      containers:
        - name: haze
          image: localhost/haze:latest
          ports:
            - {name: http, containerPort: 8080}
          env:
            - {name: HAZE_HOST, value: "0.0.0.0"}
            - {name: HAZE_DATA_DIR, value: /var/lib/haze}
            - {name: HAZE_QUEUE, value: "16"}
            - {name: HAZE_AFM_CACHE_MB, value: "1024"}
            - {name: HAZE_GPU_VOLUME_MB, value: "2048"}
          volumeMounts:
            - {name: store, mountPath: /var/lib/haze}
          readinessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 5
            timeoutSeconds: 2
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            initialDelaySeconds: 10
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          resources:
            # docs/DEPLOY.md: an idle replica is ~100 MiB; each resident volume and cached map
            # adds its size (the limits of HAZE_GPU_VOLUME_MB and HAZE_AFM_CACHE_MB).
            requests: {cpu: "2", memory: 2Gi}
            limits: {memory: 6Gi}
      volumes:
        - name: store
          persistentVolumeClaim: {claimName: haze-store}
