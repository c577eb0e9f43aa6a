#!/usr/bin/env bash
# Validates deploy/k8s with tests/validate_k8s.mjs; installs its two npm packages (pinned) once
# into the build tree.
#   tests/test_k8s.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
source_dir=$1
prefix=$2/k8s-validate
if [ ! -d "$prefix/node_modules/kubernetes-models" ] || [ ! -d "$prefix/node_modules/js-yaml" ]; then
  mkdir -p "$prefix"
  (cd "$prefix" && timeout 300 npm install --no-audit --no-fund --loglevel=error kubernetes-models@5.1.0 js-yaml@4.1.0)
fi
cp "$source_dir/tests/validate_k8s.mjs" "$prefix/"
node "$prefix/validate_k8s.mjs" "$source_dir/deploy/k8s"
