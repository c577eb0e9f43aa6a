# Three Haze replicas sharing one store volume behind nginx, which routes by volume id with
# consistent hashing (deploy/nginx/haze.conf). Runs with podman-compose and Docker Compose:
#   podman-compose -f deploy/compose.yaml up -d      (docker compose -f deploy/compose.yaml up -d)
# then use http://127.0.0.1:8080. See docs/DEPLOY.md.
x-haze: &haze
  image: localhost/haze:latest
  build:
    context: ..
    dockerfile: deploy/Dockerfile
  environment:
    HAZE_QUEUE: "16"
    HAZE_AFM_CACHE_MB: "1024"
    HAZE_GPU_VOLUME_MB: "2048"
  volumes:
    - haze-store:/var/lib/haze
  restart: unless-stopped

services:
  haze1: *haze
  haze2: *haze
  haze3: *haze
  nginx:
    image: localhost/haze-nginx:latest
    build:
      context: nginx
    ports:
      - "127.0.0.1:8080:8080"
    depends_on: [haze1, haze2, haze3]
    restart: unless-stopped

volumes:
  haze-store:
