#!/usr/bin/env bash
# Nothing lost on a real full disk: the CLI writes an EXR, a PNG and a deep EXR onto a 512 KiB
# tmpfs that is then filled up, so the next writes of the same outputs fail with ENOSPC part-way
# (the frame is far larger than the free space). Each must exit with status 2 and the system's
# reason ("No space left on device"), leave the good file already there byte-identical, and
# leave no temporary file; a new output that cannot be written must not appear at all. With the
# space freed again the same writes succeed. (tests/cli/test_cli.sh covers the same path under a
# file-size limit, which fails the write with EFBIG instead.)
# Mounting needs root (or CAP_SYS_ADMIN): elsewhere the test prints why and exits 77, which ctest
# reports as skipped, never as passed.
# Usage: full_disk.sh path/to/hairshadow
set -u
cli="$1"
skip() { echo "SKIPPED: $*"; exit 77; }
[ "$(id -u)" -eq 0 ] || skip "mounting a tmpfs needs root (running as uid $(id -u))"
work=$(mktemp -d)
disk="$work/disk"
mkdir -p "$disk"
mount -t tmpfs -o size=512k,mode=0755 hairshadow-full-disk "$disk" 2>"$work/mount.err" ||
  { reason=$(cat "$work/mount.err"); rm -rf "$work"; skip "cannot mount a tmpfs: $reason"; }
trap 'umount "$disk"; rm -rf "$work"' EXIT
passed=0
failed=0
check() {  # check "description" command...: passes when the command succeeds
  local what="$1"
  shift
  if "$@"; then passed=$((passed + 1)); else failed=$((failed + 1)); echo "FAIL: $what"; fi
}
expect_full() {  # expect_full "description" command...: exit 2 with the ENOSPC reason
  local what="$1" out status
  shift
  out=$(timeout 120 "$@" 2>&1)
  status=$?
  if [ "$status" -eq 2 ] && grep -qF "No space left on device" <<<"$out"; then
    echo "  $what: $out"
    passed=$((passed + 1))
  else
    failed=$((failed + 1))
    echo "FAIL: $what: status $status, output: $out"
  fi
}

# 3000 random straight strands (cyHair, two points each) in front of the camera: an image busy
# enough that even the PNG of the 256x256 frame is far larger than the free space, while the
# 48x32 outputs fit the disk.
python3 - "$work/many.hair" <<'PY'
import random, struct, sys
n, rng = 3000, random.Random(4)
header = b"HAIR" + struct.pack("<4I5f", n, 2 * n, 2, 1, 0.0, 0.0, 1.0, 1.0, 1.0) + b"\0" * 88
points = []
for _ in range(n):
    x, y, z = rng.uniform(-1, 1), rng.uniform(-0.5, 1.5), rng.uniform(-0.8, 1.2)
    points += [x, y, z, x + rng.uniform(-0.3, 0.3), y + rng.uniform(-0.3, 0.3), z + rng.uniform(-0.3, 0.3)]
open(sys.argv[1], "wb").write(header + struct.pack(f"<{len(points)}f", *points))
PY
cat >"$work/small.json" <<JSON
{"hair": [{"file": "$work/many.hair", "up": "z", "radius": 0.004}],
 "lights": [{"type": "sun", "direction": [0.3, 0.2, -1], "power": 3}],
 "camera": {"type": "perspective", "position": [0, -3, 0.5], "look_at": [0, 0.5, 0], "up": [0, 0, 1]},
 "render": {"width": 48, "height": 32}, "settings": {"shadow_resolution": 32}}
JSON
sed 's/"width": 48, "height": 32/"width": 256, "height": 256/; s/"shadow_resolution": 32/"shadow_resolution": 256/' \
  "$work/small.json" >"$work/big.json"

"$cli" render "$work/small.json" -o "$disk/good.exr" --png "$disk/good.png" --backend cpu >/dev/null &&
  "$cli" export-deep "$work/small.json" --light 0 -o "$disk/good_deep.exr" --backend cpu >/dev/null ||
  { echo "FAIL: the good outputs could not be written on the empty disk"; exit 1; }
for f in good.exr good.png good_deep.exr; do cp "$disk/$f" "$work/$f.before"; done
# Fill the disk: dd stops at ENOSPC; then free two 4 KiB pages (tmpfs counts pages) so each write
# gets part-way before failing.
dd if=/dev/zero of="$disk/filler" bs=1k 2>/dev/null
truncate -s -8K "$disk/filler"
echo "disk: $(df -k --output=used,avail "$disk" | tail -1 | awk '{print $1 " KiB used, " $2 " KiB free"}')"

ls -l "$disk" | awk 'NR > 1 {print "  " $5 " bytes  " $9}'
expect_full "EXR on a full disk" "$cli" render "$work/big.json" -o "$disk/good.exr" --backend cpu
expect_full "PNG on a full disk" "$cli" render "$work/big.json" -o "$work/elsewhere.exr" --png "$disk/good.png" --backend cpu
expect_full "deep EXR on a full disk" "$cli" export-deep "$work/big.json" --light 0 -o "$disk/good_deep.exr" --backend cpu
expect_full "new EXR on a full disk" "$cli" render "$work/big.json" -o "$disk/new.exr" --backend cpu
for f in good.exr good.png good_deep.exr; do check "$f is unchanged after the failed write" cmp -s "$disk/$f" "$work/$f.before"; done
check "no new file appears when it cannot be written" test ! -e "$disk/new.exr"
leftovers=$(find "$disk" -name '.*.tmp-*' | wc -l)
check "no temporary file is left ($leftovers found)" test "$leftovers" -eq 0

# The space back: the same write succeeds and replaces the good file.
rm -f "$disk/filler"
check "the write succeeds once there is space" "$cli" render "$work/small.json" -o "$disk/good.exr" --backend cpu >/dev/null
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
