#!/usr/bin/env bash
# Every program's command line (common/command_line.h): --help exits 0 with the usage; a bad
# option, a missing value or a bad number exits 2 naming the flag, before any GL or network.
# Usage: test_command_lines.sh BIN_DIR
set -uo pipefail
bin=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0
passes=0

expect() {  # expect STATUS MESSAGE_PART PROGRAM ARGS...: the exit status and a line of the output
  local status=$1 message=$2 program=$3; shift 3
  # A command line wrongly accepted would start a server or a benchmark: cut it short.
  timeout 20 "$bin/$program" "$@" >"$work/out.txt" 2>&1
  local code=$?
  if [[ $code == "$status" ]] && grep -qF -- "$message" "$work/out.txt"; then
    echo "ok: $program $*"; passes=$((passes + 1))
  else
    echo "FAILED: $program $*: exit $code (want $status), output:"; cat "$work/out.txt"; failures=$((failures + 1))
  fi
}

for program in haze haze-render haze-server haze-bench haze-stability haze-sweep haze-cloudbank; do
  expect 0 "usage: $program [options]" "$program" --help
  expect 0 "  -h, --help" "$program" -h
  expect 2 "$program: unknown option '--foo'" "$program" x.csv --foo
done

expect 2 "haze-render: -o: needs a value" haze-render scene.json -o
expect 2 "haze-render: missing -o OUT" haze-render scene.json
expect 2 "haze-render: missing SCENE.json" haze-render -o out.png
expect 2 "haze-render: unexpected argument 'b.json'" haze-render a.json b.json -o out.png
expect 2 "haze-render: --compare-dual: needs --stats" haze-render scene.json -o out.png --compare-dual
expect 2 "haze-render: --gpu-volume-mb: must be a positive integer" haze-render scene.json -o out.png --gpu-volume-mb 0
expect 2 "haze-cloudbank: missing OUT.vdb" haze-cloudbank
expect 2 "haze-cloudbank: --clouds: must be a positive integer" haze-cloudbank out.vdb --clouds -3

expect 2 "haze: missing COMMAND" haze
expect 2 "haze: unknown command 'fly'" haze fly
expect 2 "haze: upload: missing FILE" haze upload
expect 2 "haze: health: unexpected argument 'x'" haze health x
expect 2 "haze: render: missing -o OUT" haze render scene.json
expect 2 "haze: -o: only render writes a file" haze volumes -o out.png
expect 2 "haze: --server: needs a value" haze health --server

expect 2 "haze-server: --port: must be an integer from 0 to 65535, not '70000'" haze-server --port 70000
expect 2 "haze-server: --queue: must be a positive integer, not '0'" haze-server --queue 0
expect 2 "haze-server: --max-upload-mb: must be a positive integer, not '2G'" haze-server --max-upload-mb 2G
HAZE_TIMEOUT_S=soon expect 2 "haze-server: HAZE_TIMEOUT_S: must be a positive integer, not 'soon'" haze-server
HAZE_PORT=x expect 2 "haze-server: --port: must be" haze-server --port 99999  # the flag, not the variable
expect 2 "haze-server: --data-dir: needs a value" haze-server --data-dir

expect 2 "haze-bench: --runs: must be a positive integer, not 'x'" haze-bench --runs x
expect 2 "haze-bench: --width: must be a positive integer, not '-640'" haze-bench --width -640
expect 2 "haze-bench: --reference-steps: needs a value" haze-bench --reference-steps
expect 2 "haze-stability: missing OUT.csv" haze-stability --runs 3
expect 2 "haze-stability: --height: must be a positive integer, not '9O'" haze-stability out.csv --height 9O
expect 2 "haze-stability: --case: no case named 'nope'" haze-stability out.csv --case nope
expect 2 "haze-stability: --preset: must be one of draft, preview, final" haze-stability out.csv --preset fast
expect 2 "haze-sweep: missing OUT.csv" haze-sweep
expect 2 "haze-sweep: --runs: must be at most 2147483647, not '9999999999'" haze-sweep out.csv --runs 9999999999

echo "$passes passed, $failures failed"
exit $((failures > 0))
