#!/usr/bin/env bash
# The hairshadow command line on bad input: each case must exit with status 2 (a clear error), print
# a message naming the problem, and never crash (status >= 128) or hang (timeout).
# Usage: test_cli.sh path/to/hairshadow
set -u
cli="$1"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
passed=0
failed=0

expect_status() {  # expect_status STATUS "description" "substring of the output" command...
  local want="$1" what="$2" needle="$3"
  shift 3
  local out status
  out=$(timeout 120 "$@" 2>&1)
  status=$?
  if [ "$status" -eq "$want" ] && grep -qF -- "$needle" <<<"$out"; then
    passed=$((passed + 1))
  else
    failed=$((failed + 1))
    echo "FAIL: $what: status $status, output: $out"
  fi
}
expect_error() { expect_status 2 "$1" "$2" "$cli" "${@:3}"; }  # expect_error "description" "message" args...
expect_ok() { expect_status 0 "$@"; }                          # expect_ok "description" "output" command...

printf 'HAIR' >"$tmp/truncated.hair"
head -c 200 /dev/urandom >"$tmp/noise.tfx"
printf '{"hair": [{"file": "nowhere.tfx"}]}' >"$tmp/missing_hair.json"
printf '{"lights": [{"type": "sun", "power": "bright"}]}' >"$tmp/bad_power.json"
printf '{"camera": {"type": "fisheye"}}' >"$tmp/bad_camera.json"
printf '{"hair": [' >"$tmp/malformed.json"
printf '{}' >"$tmp/empty.json"
# A cyHair file with one strand of two points, one of them NaN.
python3 - "$tmp/nan.hair" <<'PY'
import struct, sys
header = b"HAIR" + struct.pack("<4I5f", 1, 2, 2, 1, 0.0, 0.0, 1.0, 1.0, 1.0) + b"\0" * 88
points = struct.pack("<6f", 0.0, 0.0, 0.0, float("nan"), 1.0, 0.0)
open(sys.argv[1], "wb").write(header + points)
PY
# The same strand without the NaN: valid input for the option errors below.
python3 - "$tmp/ok.hair" <<'PY'
import struct, sys
header = b"HAIR" + struct.pack("<4I5f", 1, 2, 2, 1, 0.0, 0.0, 1.0, 1.0, 1.0) + b"\0" * 88
points = struct.pack("<6f", 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)
open(sys.argv[1], "wb").write(header + points)
PY

expect_error "missing hair file" "cannot open" eval --hair "$tmp/none.tfx"
expect_error "truncated cyHair file" "truncated.hair" eval --hair "$tmp/truncated.hair"
expect_error "random bytes as TressFX" "noise.tfx" eval --hair "$tmp/noise.tfx"
expect_error "NaN coordinate" "non-finite" eval --hair "$tmp/nan.hair"
expect_error "shadow resolution 0" "shadow_resolution" eval --hair "$tmp/ok.hair" --shadow-res 0
expect_error "unknown method" "unknown shadow method" eval --hair "$tmp/ok.hair" --methods dc,fancy
expect_error "unknown parameter" "unknown parameter" bench --hair "$tmp/ok.hair" --set nope=1
expect_error "bad light direction" "--light-dir" eval --hair "$tmp/ok.hair" --light-dir 1,2
expect_error "scene: missing hair file" "hair[0].file" render "$tmp/missing_hair.json" -o "$tmp/o.exr"
expect_error "scene: bad power" "lights[0].power" render "$tmp/bad_power.json" -o "$tmp/o.exr"
expect_error "scene: bad camera type" "camera.type" render "$tmp/bad_camera.json" -o "$tmp/o.exr"
expect_error "scene: malformed JSON" "malformed.json" render "$tmp/malformed.json" -o "$tmp/o.exr"
expect_error "scene: empty" "empty" render "$tmp/empty.json" -o "$tmp/o.exr"
expect_error "scene: missing file" "nowhere.json" render "$tmp/nowhere.json" -o "$tmp/o.exr"

# Backends: with the Vulkan loader pointed at no driver, "vulkan" is a clear error and "auto" renders
# on the CPU, saying so; where a Vulkan device exists, "vulkan" runs the whole frame on it.
cat >"$tmp/strand.json" <<JSON
{"hair": [{"file": "$tmp/ok.hair", "up": "z", "radius": 0.01}],
 "lights": [{"type": "sun", "direction": [0.3, 0.2, -1], "power": 3}],
 "camera": {"type": "perspective", "position": [0, -3, 0.5], "look_at": [0, 0.5, 0], "up": [0, 0, 1]},
 "render": {"width": 48, "height": 32}, "settings": {"shadow_resolution": 32}}
JSON
VK_ICD_FILENAMES=/nonexistent.json expect_error "vulkan without a driver" "Vulkan" render "$tmp/strand.json" -o "$tmp/v.exr" --backend vulkan
expect_ok "auto without a driver falls back to the CPU" "on the cpu backend (camera view: cpu)" \
  env VK_ICD_FILENAMES=/nonexistent.json "$cli" render "$tmp/strand.json" -o "$tmp/a.exr" --backend auto
out=$(timeout 300 "$cli" render "$tmp/strand.json" -o "$tmp/g.exr" --backend vulkan 2>&1)
status=$?
if [ "$status" -eq 0 ]; then
  expect_ok "vulkan renders the whole frame on the device" "on the vulkan backend (camera view: vulkan)" \
    "$cli" render "$tmp/strand.json" -o "$tmp/g.exr" --backend vulkan
elif [ "$status" -eq 2 ] && grep -qF "Vulkan:" <<<"$out"; then
  echo "note: no Vulkan device here ($out); the device render case is skipped"
else
  failed=$((failed + 1))
  echo "FAIL: vulkan render: status $status, output: $out"
fi

# Frame reuse: a second frame of an unchanged scene keeps the first one's light setups ("(kept)"
# stages); --forget-kept drops them before each frame, so every frame does the whole work.
expect_ok "a repeated frame keeps its light setups" "setup (kept)" \
  "$cli" render "$tmp/strand.json" -o "$tmp/k.exr" --repeats 2 --json
out=$("$cli" render "$tmp/strand.json" -o "$tmp/k.exr" --repeats 2 --forget-kept --json 2>&1)
if [[ $? -ne 0 || "$out" == *"(kept)"* || "$out" != *'"setup"'* ]]; then
  failed=$((failed + 1))
  echo "FAIL: --forget-kept: the last frame still reused a setup, or failed: $out"
else
  passed=$((passed + 1))
fi

# Nothing lost: a write that fails (here a file-size limit of 8 KiB, the way a full disk fails a
# write) is a clear error, and the good file already at the output path stays as it was: outputs
# go to a temporary file in the same folder and are renamed into place only when complete. The
# frame is 256x256 so the EXR is far above the limit.
sed 's/"width": 48, "height": 32/"width": 256, "height": 256/' "$tmp/strand.json" >"$tmp/big.json"
"$cli" render "$tmp/strand.json" -o "$tmp/good.exr" --png "$tmp/good.png" >/dev/null 2>&1
"$cli" export-deep "$tmp/strand.json" --light 0 -o "$tmp/good_deep.exr" >/dev/null 2>&1
cp "$tmp/good.exr" "$tmp/good.exr.before"; cp "$tmp/good.png" "$tmp/good.png.before"; cp "$tmp/good_deep.exr" "$tmp/good_deep.exr.before"
expect_status 2 "EXR over a file-size limit" "File too large" bash -c "ulimit -f 8; exec \"$cli\" render \"$tmp/big.json\" -o \"$tmp/good.exr\""
expect_status 2 "PNG over a file-size limit" "File too large" bash -c "ulimit -f 8; exec \"$cli\" render \"$tmp/big.json\" -o \"$tmp/new.exr\" --png \"$tmp/good.png\"" 
sed 's/"shadow_resolution": 32}/"shadow_resolution": 256}/' "$tmp/big.json" >"$tmp/big_deep.json"
expect_status 2 "deep EXR over a file-size limit" "File too large" bash -c "ulimit -f 8; exec \"$cli\" export-deep \"$tmp/big_deep.json\" --light 0 -o \"$tmp/good_deep.exr\""
for f in good.exr good.png good_deep.exr; do
  if cmp -s "$tmp/$f" "$tmp/$f.before"; then passed=$((passed + 1)); else failed=$((failed + 1)); echo "FAIL: $f was changed by a failed write"; fi
done
leftovers=$(find "$tmp" -name '.*.tmp-*' | wc -l)
if [ "$leftovers" -eq 0 ]; then passed=$((passed + 1)); else failed=$((failed + 1)); echo "FAIL: $leftovers temporary files left behind"; fi
expect_error "output folder missing" "cannot create a file in its folder" render "$tmp/strand.json" -o "$tmp/no/such/dir/o.exr"

# A real allocation failure: an address-space limit (ulimit -v, 600 MB) under a render whose
# buffers need more, with memory_limit_mb raised so the library's own check lets it through. The
# allocation fails inside the library; the CLI must report out of memory (exit status 2), never
# die. Skipped under a sanitizer, whose shadow memory needs terabytes of address space.
if [ -z "${ASAN_OPTIONS:-}${TSAN_OPTIONS:-}" ]; then
  sed 's/"shadow_resolution": 32}/"shadow_resolution": 16384, "memory_limit_mb": 65536}/' "$tmp/strand.json" >"$tmp/huge.json"
  expect_status 2 "allocation failure under ulimit -v" "out of memory" \
    bash -c "ulimit -v 600000; exec \"$cli\" render \"$tmp/huge.json\" -o \"$tmp/huge.exr\" --backend cpu --method exact"
fi

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
