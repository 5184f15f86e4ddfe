#!/usr/bin/env bash
# Builds the `hairshadow` CLI of an earlier commit (default: 899f7b8, the last before the tile
# restructuring of issue 12) in out/base, for scripts/make_results.py --base-cli and
# scripts/bench_compare.py. Prints the binary's path.
set -euo pipefail
cd "$(dirname "$0")/.."
commit="${1:-899f7b8}"
dir="out/base/$commit"
if [ ! -x "$dir/build/hairshadow" ]; then
  rm -rf "$dir" && mkdir -p "$(dirname "$dir")"
  git worktree add --force --detach "$dir" "$commit" >&2
  cmake -S "$dir" -B "$dir/build" -DCMAKE_BUILD_TYPE=Release -DHS_BUILD_TESTS=OFF >&2
  cmake --build "$dir/build" -j "$(nproc)" --target hairshadow_cli >&2
fi
echo "$dir/build/hairshadow"
