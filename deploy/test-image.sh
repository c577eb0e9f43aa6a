#!/usr/bin/env bash
# Builds deploy/Dockerfile with podman, runs it, uploads the bundled smoke, renders a PNG
# through the container, restarts it on the same data volume and checks the volume is still
# there, then removes the container, the data volume and (unless KEEP_IMAGE=1) the image.
# Needs root (apt-get installs podman, runc and debootstrap when missing). With no registry,
# the Dockerfile's debian:bookworm-slim is made locally with debootstrap.
#   deploy/test-image.sh            # about 15 minutes on 2 cores, most of it the build
set -euo pipefail
cd "$(dirname "$0")/.."
image=localhost/haze:test
name=haze-image-test-$$
data=haze-image-test-data-$$
podman_run=(podman --runtime runc)
limits=(--ulimit nofile=1024:1024 --ulimit nproc=1024:1024)

missing=()
for tool in podman runc debootstrap curl; do command -v "$tool" > /dev/null || missing+=("$tool"); done
if ((${#missing[@]})); then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}"; fi

cleanup() {
  "${podman_run[@]}" rm -f "$name" > /dev/null 2>&1 || true
  "${podman_run[@]}" volume rm -f "$data" > /dev/null 2>&1 || true
  [ "${KEEP_IMAGE:-0}" = 1 ] || "${podman_run[@]}" rmi -f "$image" > /dev/null 2>&1 || true
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; "${podman_run[@]}" logs "$name" 2>&1 | tail -20 || true; exit 1; }

# 1. The base image, made locally when absent (the FROM line resolves to localhost/).
if ! podman image exists localhost/debian:bookworm-slim; then
  root=$(mktemp -d)
  debootstrap --variant=minbase bookworm "$root" > /dev/null
  tar -C "$root" -c . | podman import - localhost/debian:bookworm-slim > /dev/null
  rm -rf "$root"
fi

# 2. Build.
start=$(date +%s)
# Docker format: podman's default OCI format has no HEALTHCHECK and drops it.
"${podman_run[@]}" build --format docker "${limits[@]}" -f deploy/Dockerfile -t "$image" .
echo "built $image in $(( $(date +%s) - start )) s; $(podman image inspect "$image" --format '{{.Size}}' | awk '{printf "%.0f MB", $1 / 1e6}')"
healthcheck=$(podman image inspect "$image" --format '{{.Config.Healthcheck}}')
case "$healthcheck" in *healthz*) echo "healthcheck: $healthcheck" ;; *) fail "the image lost its HEALTHCHECK: '$healthcheck'" ;; esac
echo "where the size goes (installed packages, KB):"
"${podman_run[@]}" run --rm "${limits[@]}" --entrypoint sh "$image" -c \
  "dpkg-query -Wf '\${Installed-Size}\t\${Package}\n' | sort -n | tail -12; du -sh /usr/local/bin"

# 3. Run on a free loopback port with a named data volume.
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
run() {
  "${podman_run[@]}" run -d "${limits[@]}" --name "$name" -p "127.0.0.1:$port:8080" -v "$data:/var/lib/haze" "$image" > /dev/null
  for _ in $(seq 1 150); do curl -fsS --max-time 2 "http://127.0.0.1:$port/healthz" > "$work/health.json" 2>/dev/null && return 0; sleep 0.2; done
  fail "the container did not answer /healthz"
}
work=$(mktemp -d)
run
python3 - "$work/health.json" <<'PY' || fail "unexpected /healthz: $(cat "$work/health.json")"
import json, sys
h = json.load(open(sys.argv[1]))
assert h["status"] == "ok" and h["egl_platform"] in ("surfaceless", "device") and h["gl"]["renderer"], h
print("healthz:", h["egl_platform"], "platform,", h["gl"]["renderer"])
PY
# The image's own HEALTHCHECK, run the way the container engine runs it.
for _ in $(seq 1 20); do "${podman_run[@]}" healthcheck run "$name" > /dev/null 2>&1 && break; sleep 0.5; done
"${podman_run[@]}" healthcheck run "$name" > /dev/null || fail "the HEALTHCHECK does not pass"
echo "healthcheck passes"
user=$("${podman_run[@]}" exec "$name" id -un)
[ "$user" = haze ] || fail "the server runs as $user, not haze"

# 4. Upload the bundled smoke and render a PNG through the container.
id=$(curl -fsS --max-time 60 -H 'Content-Type: application/octet-stream' \
       --data-binary @tests/data/ImageEngine_cortex_smoke.vdb "http://127.0.0.1:$port/v1/volumes" |
     python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
curl -fsS --max-time 120 -H 'Content-Type: application/json' -d '{"quality": "draft", "output": {"width": 160, "height": 90}}' \
     -o "$work/render.png" "http://127.0.0.1:$port/v1/volumes/$id/render"
[ "$(head -c 8 "$work/render.png" | od -An -tx1 | tr -d ' ')" = 89504e470d0a1a0a ] || fail "the render is not a PNG"
echo "rendered $(stat -c %s "$work/render.png") bytes of PNG through the container"
cp "$work/render.png" "${OUT_PNG:-/dev/null}" 2>/dev/null || true

# 5. Restart on the same data volume: the volume is still there.
"${podman_run[@]}" rm -f "$name" > /dev/null
run
code=$(curl -s -o /dev/null -w '%{http_code}' --max-time 10 "http://127.0.0.1:$port/v1/volumes/$id")
[ "$code" = 200 ] || fail "after a restart on the same data volume, GET /v1/volumes/$id answered $code"
echo "after a restart on the same data volume, volume ${id:0:12} is still there"
rm -rf "$work"
echo "image: 1 passed, 0 failed"
