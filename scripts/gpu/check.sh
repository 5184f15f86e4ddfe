#!/usr/bin/env bash
# Runs on the GPU machine (see scripts/gpu/pack.sh): the Vulkan parity tests on the real device,
# then the numbers docs/RESULTS.md asks for, all under $OUT (one file each):
#   card.txt            the GPU and driver
#   parity.txt          hs_tests --gtest_filter='Vulkan*' (parity against the CPU backend)
#   bench_1024.json     hairshadow bench --backend vulkan, Sintel, sun above front, 1024^2
#   bench_2048.json     the same at 2048^2 (dc, dc-fused, dc-plus, dom, depth: ratios to depth in the JSON)
#   frame_1080.json     hairshadow render examples/sintel.json at 1920x1080, 5 frames on one backend
#   cpu_1080.json       the same frame on the CPU backend of that machine (16 cores), for the ratio
# Expected on a discrete GPU (not yet measured: no device has been lent since the tile programs):
#   parity.txt   every Vulkan* test passes; VulkanTilePrograms.FitTheDevicesSharedMemory prints
#                dc_tiles_48k (5376 fragments per 8x8 block, 48904 bytes) where the device gives a
#                workgroup 48 KiB, dc_tiles_32k on 32 KiB (dcplus_tiles_* alike)
#   bench_*.json dc, dc-fused and dc-plus list their passes as before, the whole tile program's time under
#                "depth range" (0 ms under the others); "blocks" says where the 8x8 blocks kept
#                their fragments: "shared" (memory), "spilled" (to the spill buffer: the
#                prototype study has 0.7 % of blocks over 48 KiB at 1024^2), "rewalked" (per
#                pass: 0 unless the spill buffer's bound was reached; "fallback_tiles" too),
#                "spill_bytes", "peak_fragments" (the fullest block); "rasterizations" is 2 where
#                none re-walked. The script prints them. Target: dc at 1024^2 <= 1 ms of device time.
set -u
out="${OUT:-out/gpu}"
mkdir -p "$out"
if [ -z "${HS_GPU_CHECK_HERE:-}" ]; then  # set to try the script on a machine with its own loader
  for f in .gl/*.deb; do dpkg -x "$f" /; done
  ldconfig
fi
if [ -e /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json ]; then
  export VK_DRIVER_FILES=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
  export __EGL_VENDOR_LIBRARY_FILENAMES=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
fi
export LD_LIBRARY_PATH="$PWD/.gpu/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export HS_SHARED_DATA="$PWD/.gpu/data"
if [ ! -e ../shared/data/sintel ]; then  # examples/sintel.json's paths (the device gets no ../shared)
  mkdir -p ../shared/data && ln -s "$PWD/.gpu/data/sintel" ../shared/data/sintel
fi
bin=.gpu/bin
hair=(--hair .gpu/data/sintel/sintel_hair.tfx --up y --light-dir 0.4,0.3,-1)
{ nvidia-smi -L; nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv; } >"$out/card.txt" 2>&1
timeout 240 "$bin/hs_tests" --gtest_filter='Vulkan*' >"$out/parity.txt" 2>&1
echo "parity: exit $?" >>"$out/card.txt"
for res in 1024 2048; do
  timeout 60 "$bin/hairshadow" bench "${hair[@]}" --shadow-res "$res" --methods dc,dc-fused,dc-plus,dom,depth \
    --repeats 10 --warmup 2 --backend vulkan --json >"$out/bench_$res.json" 2>>"$out/card.txt"
done
timeout 60 "$bin/hairshadow" render examples/sintel.json -o /tmp/frame.exr --width 1920 --height 1080 \
  --backend vulkan --repeats 5 --cpu-error --json >"$out/frame_1080.json" 2>>"$out/card.txt"
timeout 60 "$bin/hairshadow" render examples/sintel.json -o /tmp/frame_cpu.exr --width 1920 --height 1080 \
  --backend cpu --repeats 2 --json >"$out/cpu_1080.json" 2>>"$out/card.txt"
tail -3 "$out/parity.txt"
cat "$out/card.txt"
# Per bench and method: the wall time and where the tile programs' blocks kept their fragments.
for f in "$out"/bench_*.json; do
  python3 - "$f" <<'EOF' || grep -A8 '"blocks"' "$f"
import json, sys
path = sys.argv[1]
for method, r in json.load(open(path)).items():
    b = r.get("blocks", {})
    print(f"{path.rsplit('/', 1)[-1]} {method}: {r['median_ms']:.3f} ms, x{r['ratio_to_depth']:.2f} depth, "
          f"{r['rasterizations']} walks; blocks {b.get('shared', 0)} shared, {b.get('spilled', 0)} spilled "
          f"({b.get('spill_bytes', 0) / 2**20:.1f} MiB), {b.get('rewalked', 0)} re-walked, "
          f"fullest {b.get('peak_fragments', 0)} fragments")
EOF
done
