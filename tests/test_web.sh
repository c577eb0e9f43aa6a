#!/usr/bin/env bash
# The web page in headless Chromium (tests/web/test_page.mjs); installs playwright-core
# (pinned, no browser download) once into the build tree, offline after that. Skipped (77)
# without /usr/bin/chromium (scripts/bootstrap installs it).
#   tests/test_web.sh SERVER_BINARY SOURCE_DIR BUILD_DIR
set -euo pipefail
server=$1 source_dir=$2 build_dir=$3
if [ ! -x /usr/bin/chromium ]; then
  echo "SKIPPED: no /usr/bin/chromium (apt-get install chromium)"
  exit 77
fi
prefix=$build_dir/web-test
if [ ! -f "$prefix/node_modules/playwright-core/package.json" ]; then
  mkdir -p "$prefix"
  (cd "$prefix" && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 timeout 300 npm install --save-exact --no-audit --no-fund --loglevel=error playwright-core@1.66.0)
fi
mkdir -p "$build_dir/test-output"
cp "$source_dir/tests/web/test_page.mjs" "$prefix/"
node "$prefix/test_page.mjs" "$server" "$source_dir" "$build_dir/test-output"
