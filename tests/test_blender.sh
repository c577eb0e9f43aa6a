#!/usr/bin/env bash
# The Blender add-on: in headless Blender the translation unit tests, then the end-to-end
# preview through a real haze-server and the small Cycles cross-checks (the lit smoke, the
# blackbody fire); then Blender with its UI under Xvfb, the operator invoked from a 3D viewport
# (modal, request off the UI thread).
#   tests/test_blender.sh HAZE_SERVER_BINARY SOURCE_DIR BUILD_DIR
set -euo pipefail
server_bin=$1
source_dir=$2
build_dir=$3
command -v blender > /dev/null || { echo "blender is not installed (scripts/bootstrap installs it)"; exit 1; }
work=$(mktemp -d)
server_pid=
cleanup() { [ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null; wait 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
zip=$("$source_dir/scripts/build-blender-addon" "$build_dir/haze_preview.zip")
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"$server_bin" --port "$port" --data-dir "$work/data" > "$work/server.log" 2>&1 &
server_pid=$!
for _ in $(seq 1 100); do curl -fsS -o /dev/null "http://127.0.0.1:$port/healthz" 2>/dev/null && break; sleep 0.1; done
blender_run() { timeout 600 blender -b --factory-startup --python-exit-code 1 --python "$@" 2>&1 | grep -vE '^(Read|Fra:|Blender quit|Saved:| Time:)'; }
blender_run "$source_dir/tests/blender/test_translate.py" -- "$source_dir" "$zip"
blender_run "$source_dir/tests/blender/test_addon.py" -- "$source_dir" "$zip" "http://127.0.0.1:$port" 64 48 32
blender_run "$source_dir/tests/blender/test_fire.py" -- "$source_dir" "$zip" "http://127.0.0.1:$port" 64 48 32
timeout 300 xvfb-run -a -s "-screen 0 1280x800x24" blender --factory-startup --python-exit-code 1 \
  --python "$source_dir/tests/blender/test_modal.py" -- "$source_dir" "$zip" "http://127.0.0.1:$port" 2>&1 |
  grep -E 'passed|FAIL|ticks'
