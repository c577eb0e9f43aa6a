#!/usr/bin/env bash
# Scale-out on loopback: three haze-server processes sharing one data folder behind Debian's
# nginx with deploy/nginx/haze.conf (the compose file's routing). Through nginx it uploads the
# bundled volumes, renders one volume with several cameras (cache hits on one backend), checks
# the volumes spread over more than one backend, kills that backend with SIGKILL and renders
# its volume again through the others, then shuts everything down. Every request has a time
# limit; the whole script stops by itself.
#   tests/test_scale_out.sh HAZE_SERVER_BINARY SOURCE_DIR
set -euo pipefail
server_bin=$1
source_dir=$2
nginx_bin=$(command -v nginx || echo /usr/sbin/nginx)
[ -x "$nginx_bin" ] || { echo "nginx is not installed (scripts/bootstrap installs it)"; exit 1; }
work=$(mktemp -d)
chmod 755 "$work"  # nginx workers run as an unprivileged user when started as root
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; for f in "$work"/*.log; do echo "== $f"; tail -20 "$f"; done; exit 1; }
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
http() { curl -sS --max-time 60 "$@"; }
wait_for() {  # URL
  for _ in $(seq 1 100); do http -o /dev/null "$1" 2>/dev/null && return 0; sleep 0.1; done
  fail "$1 did not answer"
}

# 1. Three replicas, one store.
mkdir -p "$work/data"
ports=()
for i in 0 1 2; do
  ports[$i]=$(free_port)
  "$server_bin" --port "${ports[$i]}" --data-dir "$work/data" > "$work/haze$i.log" 2>&1 &
  pids[$i]=$!
done
for i in 0 1 2; do wait_for "http://127.0.0.1:${ports[$i]}/healthz"; done

# 2. nginx with the compose file's routing; only the replica list and the port differ.
lb=$(free_port)
mkdir -p "$work/nginx"
for i in 0 1 2; do echo "server 127.0.0.1:${ports[$i]} max_fails=1 fail_timeout=10s;"; done > "$work/nginx/servers.conf"
sed "s/listen 8080;/listen 127.0.0.1:$lb;/" "$source_dir/deploy/nginx/haze.conf" > "$work/nginx/haze.conf"
cat > "$work/nginx/nginx.conf" <<CONF
worker_processes 1;
pid $work/nginx/nginx.pid;
error_log $work/nginx-error.log warn;
events { worker_connections 256; }
http {
  access_log $work/nginx-access.log;
  client_body_temp_path $work/nginx/body;
  proxy_temp_path $work/nginx/proxy;
  fastcgi_temp_path $work/nginx/fastcgi;
  uwsgi_temp_path $work/nginx/uwsgi;
  scgi_temp_path $work/nginx/scgi;
  include haze.conf;
}
CONF
"$nginx_bin" -p "$work/nginx" -c "$work/nginx/nginx.conf" -g 'daemon off;' > "$work/nginx.log" 2>&1 &
pids[3]=$!
base="http://127.0.0.1:$lb"
wait_for "$base/healthz"

# 3. Upload every bundled volume the server accepts.
ids=()
for file in "$source_dir"/tests/data/*.vdb; do
  code=$(http -o "$work/upload.json" -w '%{http_code}' -H 'Content-Type: application/octet-stream' \
              --data-binary "@$file" "$base/v1/volumes")
  case $code in
    201|200) ids+=("$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["id"])' "$work/upload.json")") ;;
    400|413|415|422) ;;  # refused with its reason (level sets, points, not a VDB, ...)
    *) fail "upload of $file answered $code" ;;
  esac
done
[ "${#ids[@]}" -ge 6 ] || fail "only ${#ids[@]} volumes were accepted"
echo "uploaded ${#ids[@]} volumes through nginx"

render() {  # ID CAMERA_Z -> prints "status cache upstream"
  local body="{\"quality\": \"draft\", \"output\": {\"width\": 48, \"height\": 27}, \"camera\": {\"position\": [0, 0, $2], \"look_at\": [0, 0, 0], \"up\": [0, 1, 0], \"fov_y_deg\": 90}}"
  http -o "$work/render.png" -D "$work/headers" -w '%{http_code}' -H 'Content-Type: application/json' \
       -d "$body" "$base/v1/volumes/$1/render" > "$work/code"
  local cache upstream
  cache=$(grep -i '^x-haze-afm-cache:' "$work/headers" | tr -d '\r' | awk '{print $2}')
  upstream=$(grep -i '^x-haze-upstream:' "$work/headers" | tr -d '\r' | awk '{print $NF}')  # the last one tried
  echo "$(cat "$work/code") $cache $upstream"
}

# 4. One volume, several cameras: one backend, the map built once.
first=${ids[0]}
read -r code cache home < <(render "$first" 100)
[ "$code" = 200 ] || fail "first render answered $code"
for z in 150 200 250; do
  read -r code cache upstream < <(render "$first" "$z")
  [ "$code" = 200 ] || fail "render answered $code"
  [ "$cache" = hit ] || fail "camera z=$z: AFM cache $cache (want hit: same light, same backend)"
  [ "$upstream" = "$home" ] || fail "camera z=$z went to $upstream, not $home"
done
hits=$(http "http://$home/metrics" | awk '/^haze_afm_cache_hits_total/ {print $2}')
[ "${hits:-0}" -ge 3 ] || fail "$home reports $hits AFM cache hits, want at least 3"
echo "volume ${first:0:12}: 4 renders on $home, $hits cache hits there"

# 5. The volumes spread over more than one backend.
declare -A seen
for id in "${ids[@]}"; do
  read -r code cache upstream < <(render "$id" 200)
  [ "$code" = 200 ] || fail "render of $id answered $code"
  seen[$upstream]=1
done
[ "${#seen[@]}" -ge 2 ] || fail "all ${#ids[@]} volumes went to one backend: ${!seen[*]}"
echo "${#ids[@]} volumes spread over ${#seen[@]} backends"

# 6. SIGKILL the first volume's backend: its volume still renders (a miss) through the others.
for i in 0 1 2; do
  if [ "127.0.0.1:${ports[$i]}" = "$home" ]; then kill -9 "${pids[$i]}"; wait "${pids[$i]}" 2>/dev/null || true; fi
done
read -r code cache upstream < <(render "$first" 300)
[ "$code" = 200 ] || fail "after the kill, render answered $code"
[ "$upstream" != "$home" ] || fail "after the kill, the render still reports $home"
[ "$cache" = miss ] || fail "after the kill, the AFM cache says $cache on a fresh backend"
read -r code cache upstream2 < <(render "$first" 350)
[ "$code" = 200 ] && [ "$cache" = hit ] && [ "$upstream2" = "$upstream" ] ||
  fail "the volume's new home did not keep it: $code $cache $upstream2"
echo "after SIGKILL of $home: volume ${first:0:12} renders on $upstream (miss, then hit)"

# 7. The shared store: the same new upload to every live backend at once, then a delete on one
# seen by the other.
live=()
for i in 0 1 2; do [ "127.0.0.1:${ports[$i]}" = "$home" ] || live+=("127.0.0.1:${ports[$i]}"); done
python3 -c 'import sys; sys.stdout.buffer.write(open(sys.argv[1], "rb").read() + b"\0" * 16)' \
  "$source_dir/tests/data/ImageEngine_cortex_smoke.vdb" > "$work/padded.vdb"  # new bytes, still a VDB
for backend in "${live[@]}"; do
  http -o /dev/null -w '%{http_code}\n' -H 'Content-Type: application/octet-stream' --data-binary "@$work/padded.vdb" \
       "http://$backend/v1/volumes" > "$work/concurrent-$backend" &
done
accepted=0
for backend in "${live[@]}"; do
  for _ in $(seq 1 300); do [ -s "$work/concurrent-$backend" ] && break; sleep 0.1; done
  code=$(cat "$work/concurrent-$backend")
  case $code in 200|201) accepted=$((accepted + 1)) ;; *) fail "concurrent upload to $backend answered $code" ;; esac
done
padded=$(sha256sum "$work/padded.vdb" | cut -d' ' -f1)
[ -f "$work/data/volumes/$padded.vdb" ] && cmp -s "$work/padded.vdb" "$work/data/volumes/$padded.vdb" ||
  fail "the concurrently uploaded volume is missing or differs"
[ -z "$(ls -A "$work/data/tmp")" ] || fail "temporary files left behind: $(ls "$work/data/tmp")"
code=$(http -o /dev/null -w '%{http_code}' -X DELETE "http://${live[0]}/v1/volumes/$padded")
[ "$code" = 200 ] || fail "delete answered $code"
code=$(http -o /dev/null -w '%{http_code}' "http://${live[1]}/v1/volumes/$padded")
[ "$code" = 404 ] || fail "after a delete on ${live[0]}, ${live[1]} answered $code, not 404"
echo "shared store: $accepted concurrent uploads of one volume, one file, no leftovers; a delete seen by the other backend"
echo "scale-out: 1 passed, 0 failed"
