#!/usr/bin/env bash
# Installs the built project into a temporary prefix, then configures, builds and runs a consumer project against it.
set -euo pipefail
build_dir="$1"
source_dir="$2"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cmake --install "$build_dir" --prefix "$work/prefix" > "$work/install.log"
cmake -S "$source_dir/tests/install/consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_BUILD_TYPE=Release > "$work/configure.log"
cmake --build "$work/consumer" > "$work/build.log"
"$work/consumer/consumer" "$work/prefix/share/ferroclimb/config/magnecko.yaml" \
  "$work/prefix/share/ferroclimb/datasets/scenes/wall.yaml"
test -x "$work/prefix/bin/ferroclimb"
