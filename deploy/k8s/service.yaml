apiVersion: v1
kind: Service
metadata:
  name: haze
  labels: {app.kubernetes.io/name: haze}
spec:
  selector: {app.kubernetes.io/name: haze}
  ports:
    - {name: http, port: 8080, targetPort: http}
