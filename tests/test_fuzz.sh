#!/usr/bin/env bash
# Fuzzing: builds the libFuzzer targets of fuzz/ with clang (ASan + UBSan) into BUILD_DIR/fuzz
# and runs each briefly, seeded with the bundled scenes and the small bundled .vdb files plus
# the hostile ones. A crash, a leak, undefined behaviour or an escaping exception fails it.
#   tests/test_fuzz.sh SOURCE_DIR BUILD_DIR [SECONDS_PER_TARGET]   (default 10)
set -euo pipefail
src=$1
build=$2
seconds=${3:-10}
command -v clang++ > /dev/null || { echo "clang++ is not installed (scripts/bootstrap installs it)"; exit 1; }
out=$build/fuzz
mkdir -p "$out"
flags=(-std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
       -I"$src/renderer" -I"$src/server" -Wall -Wextra)
# Rebuilt only when a source is newer than the binary.
build_target() {
  local name=$1; shift
  local newest
  newest=$(ls -t "$@" "$src/renderer/error.h" "$src/renderer/scene.h" "$src/server/inspect.h" | head -1)
  if [[ ! -x $out/$name || $newest -nt $out/$name ]]; then clang++ "${flags[@]}" "$@" -o "$out/$name"; fi
}
build_target fuzz_scene "$src/fuzz/fuzz_scene.cpp" "$src/renderer/scene.cpp"
build_target fuzz_inspect "$src/fuzz/fuzz_inspect.cpp" "$src/server/inspect.cpp"

# Seeds: copies, so libFuzzer's additions stay out of the source tree.
rm -rf "$out/scene-corpus" "$out/vdb-corpus"
mkdir -p "$out/scene-corpus" "$out/vdb-corpus"
cp "$src"/tests/scenes/*.json "$out/scene-corpus/"
for f in Autodesk_arnold-usd_torus01.vdb PixarAnimationStudios_OpenUSD_densityAndHeat.vdb \
         PixarAnimationStudios_OpenUSD_smoke_000001.vdb hostile/torus01_crashes_reader.vdb; do
  cp "$src/tests/data/$f" "$out/vdb-corpus/"
done

run() {
  local name=$1 corpus=$2; shift 2
  local log=$out/$name.log
  if ! "$out/$name" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 "$@" "$corpus" > "$log" 2>&1; then
    tail -40 "$log"
    echo "FAIL: $name"
    exit 1
  fi
  echo "$name: $(grep -E '^#[0-9]+.*(DONE|pulse)' "$log" | tail -1)"
}
run fuzz_scene "$out/scene-corpus" -max_len=4096
HAZE_INSPECT=$build/bin/haze-inspect run fuzz_inspect "$out/vdb-corpus" -max_len=100000
echo "fuzz: 2 passed, 0 failed"
