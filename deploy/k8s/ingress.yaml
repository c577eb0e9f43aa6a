# ingress-nginx: renders by volume id are routed by consistent hashing of the request URI
# (/v1/volumes/{id}/render), as deploy/nginx/haze.conf does, so each volume's AFM cache stays
# on one pod and a pod's loss moves only its share. Everything else is spread.
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: haze-renders
  annotations:
    nginx.ingress.kubernetes.io/use-regex: "true"
    nginx.ingress.kubernetes.io/upstream-hash-by: "$request_uri"
    nginx.ingress.kubernetes.io/proxy-read-timeout: "120"
spec:
  ingressClassName: nginx
  rules:
    - http:
        paths:
          - path: /v1/volumes/[0-9a-f]{64}/render
            pathType: ImplementationSpecific
            backend:
              service:
                name: haze
                port: {name: http}
---
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: haze
  annotations:
    nginx.ingress.kubernetes.io/proxy-body-size: 2048m
    nginx.ingress.kubernetes.io/proxy-read-timeout: "120"
spec:
  ingressClassName: nginx
  rules:
    - http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: haze
                port: {name: http}
