#!/usr/bin/env bash
# haze-render end to end: outputs, --stats, passes left out, and exit codes with messages.
# Usage: test_haze_render.sh path/to/haze-render path/to/tests
set -euo pipefail
render=$1
tests=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0
passes=0
check() {  # check NAME CONDITION...
  local name=$1; shift
  if "$@"; then echo "ok: $name"; passes=$((passes + 1)); else echo "FAILED: $name"; failures=$((failures + 1)); fi
}

# A scene with a relative volume path, resolved against the scene file's folder.
mkdir -p "$work/scenes"
cp "$tests/data/Autodesk_arnold-usd_torus01.vdb" "$work/torus.vdb"
cat >"$work/scenes/torus.json" <<'JSON'
{"volume": "../torus.vdb", "medium": {"density_scale": 0.2},
 "solids": [{"type": "plane", "point": [0, -2, 0], "normal": [0, 1, 0]}],
 "quality": "draft", "output": {"width": 64, "height": 36}}
JSON
"$render" "$work/scenes/torus.json" -o "$work/torus.png" --stats >"$work/stats.json"
check "png signature" test "$(head -c 8 "$work/torus.png" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a"
check "stats name the passes" python3 - "$work/stats.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
assert s["method"] == "afm" and s["image"] == {"width": 64, "height": 36, "format": "png"}, s
assert {"light_map_0", "shadow_map_0", "camera"} <= set(s["passes"]), s["passes"]
assert s["quality"]["preset"] == "draft" and s["quality"]["coefficients"] == 24, s["quality"]
PY

"$render" "$work/scenes/torus.json" -o "$work/cmp.png" --stats --compare-dual >"$work/compare.json"
check "compare-dual reports the error against dual" python3 - "$work/compare.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))["compare_dual"]
assert 0 < c["relative_rmse"] < 0.1 and 0 < c["max_abs"] < 1 and c["psnr_8bit_db"] > 25 and c["dual_ms"] > 0, c
PY

"$render" "$work/scenes/torus.json" -o "$work/torus.exr"
check "exr magic" test "$(head -c 4 "$work/torus.exr" | od -An -tx1 | tr -d ' \n')" = "762f3101"

# No solids: no shadow-map pass. No lights: no light pass at all. Dual: no map.
variant() {  # variant NAME PYTHON_EXPRESSION_ON_SCENE: writes scenes/NAME.json from torus.json
  python3 - "$work/scenes/torus.json" "$work/scenes/$1.json" "$2" <<'PY'
import json, sys
scene = json.load(open(sys.argv[1]))
exec(sys.argv[3])
json.dump(scene, open(sys.argv[2], "w"))
PY
}
variant nosolids 'del scene["solids"]'
variant nolights 'del scene["solids"]; scene["lights"] = []'
variant dual 'del scene["solids"]; scene["method"] = "dual"'
"$render" "$work/scenes/nosolids.json" -o "$work/a.png" --stats >"$work/nosolids.json"
check "no solids, no shadow map" python3 -c "import json,sys; p=json.load(open('$work/nosolids.json'))['passes']; sys.exit('shadow_map_0' in p or 'light_map_0' not in p)"
"$render" "$work/scenes/nolights.json" -o "$work/a.png" --stats >"$work/nolights.json"
check "no lights, no light pass" python3 -c "import json,sys; p=json.load(open('$work/nolights.json'))['passes']; sys.exit(any(k.startswith('light_map') for k in p))"
"$render" "$work/scenes/dual.json" -o "$work/a.png" --stats >"$work/dual.json"
check "dual builds no map" python3 -c "import json,sys; s=json.load(open('$work/dual.json')); sys.exit(s['method'] != 'dual' or any(k.startswith('light_map') for k in s['passes']))"

# Refusals: exit 2 and a message naming the field or the file.
expect_refusal() {  # expect_refusal NAME SCENE_JSON EXPECTED_MESSAGE_PART
  echo "$2" >"$work/bad.json"
  set +e
  "$render" "$work/bad.json" -o "$work/bad.png" 2>"$work/err.txt"
  local code=$?
  set -e
  check "$1: exit 2" test "$code" = 2
  check "$1: message" grep -qF -- "$3" "$work/err.txt"
}
expect_refusal "bad fov" '{"volume": "torus.vdb", "camera": {"fov_y_deg": 0}}' "camera.fov_y_deg: must be in (0, 180)"
expect_refusal "unknown key" '{"volume": "torus.vdb", "lightz": []}' "lightz: unknown field"
expect_refusal "not json" '{"volume": ' "scene: is not valid JSON"
cp "$tests/data/elliotchance_vsql_test.vdb" "$work/fake.vdb"
expect_refusal "not a vdb" '{"volume": "fake.vdb"}' "$work/fake.vdb: not a readable OpenVDB file"
expect_refusal "missing file" '{"volume": "nowhere.vdb"}' "nowhere.vdb: cannot open the file"
cp "$tests/data/ImageEngine_cortex_sphere.vdb" "$work/sphere.vdb"
expect_refusal "level set" '{"volume": "sphere.vdb"}' "is a level set"
set +e
"$render" "$work/scenes/torus.json" -o "$work/out.jpg" 2>"$work/err.txt"; code=$?
set -e
check "bad output extension: exit 2" test "$code" = 2

echo "$passes passed, $failures failed"
exit $((failures > 0))
