apiVersion: apps/v1
kind: Deployment
metadata:
  name: haze
spec:
  template:
    spec:
      containers:
        - name: haze
          env:
            - {name: NVIDIA_DRIVER_CAPABILITIES, value: "graphics,compute,utility"}
            - {name: NVIDIA_VISIBLE_DEVICES, value: all}
            - {name: HAZE_EGL_PLATFORM, value: device}
          resources:
            limits: {nvidia.com/gpu: 1, memory: 6Gi}
