#!/usr/bin/env bash
# The long fuzz runs of docs/RELIABILITY.md §4: each named target for SECONDS, one after another,
# at nice 19 so a shared machine only lends it idle CPU. A finding does not end the run: it is
# kept in OUT/crash-<target>-* and the target restarts for the time left, so one shallow crash
# cannot hide the rest. The working corpus grows in OUT/<target>; merge it into fuzz/corpus with
# -merge=1 afterwards (see fuzz/README.md). A finding that is already in a working corpus (libFuzzer
# names corpus files and artifacts by the input's SHA-1) would stop every restart while the corpus
# loads: it is moved to OUT/quarantine-<target>/ instead.
#   [FUZZ_BUILD=build-fuzz] fuzz/long_run.sh SECONDS OUT target...
# FUZZ_BUILD=build-fuzz-noasan runs a tree configured with HS_SANITIZE=undefined (no ASan): the EXR
# target there is not slowed by ASan poisoning OpenEXR's large speculative allocations.
set -u
seconds=$1; out=$2; shift 2
root=$(cd "$(dirname "$0")/.." && pwd)
build=${FUZZ_BUILD:-build-fuzz}
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export LSAN_OPTIONS=suppressions=$root/tests/sanitizers/lsan.supp
mkdir -p "$out"
for t in "$@"; do
  mkdir -p "$out/$t"
  start=$(date +%s); end=$((start + seconds)); part=0
  echo "$t start $(date -u +%FT%TZ) ($build)" >> "$out/summary.txt"
  while now=$(date +%s); [ "$now" -lt "$end" ]; do
    part=$((part + 1))
    # Seeds: the committed corpus and the short runs' working corpus (read only; new inputs go
    # to the first directory).
    seeds=("$root/fuzz/corpus/$t"); [ -d "$root/out/fuzz/$t" ] && seeds+=("$root/out/fuzz/$t")
    nice -n 19 "$root/$build/fuzz_$t" -max_total_time=$((end - now)) -timeout=30 -rss_limit_mb=2560 \
      -max_len=65536 -print_final_stats=1 -artifact_prefix="$out/crash-$t-" \
      "$out/$t" "${seeds[@]}" > "$out/$t.$part.log" 2>&1
    rc=$?
    if [ "$rc" -ne 0 ]; then
      for artifact in "$out"/crash-"$t"-*; do
        sha=${artifact##*-}
        for d in "$out/$t" "$root/out/fuzz/$t"; do
          [ -f "$d/$sha" ] && mkdir -p "$out/quarantine-$t" && mv "$d/$sha" "$out/quarantine-$t/" &&
            echo "$t: $d/$sha quarantined" >> "$out/summary.txt"
        done
      done
    fi
    echo "$t part $part rc $rc $(date -u +%FT%TZ) $(( $(date +%s) - now )) s" >> "$out/summary.txt"
  done
  echo "$t end $(date -u +%FT%TZ) wall $(( $(date +%s) - start )) s" >> "$out/summary.txt"
done
