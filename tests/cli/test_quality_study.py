#!/usr/bin/env python3
"""Smoke test of scripts/quality_study.py on a small synthetic groom (not Sintel, no Cycles, no
renders): every section runs, the document and its plots are written, and a second run takes every
result from the cache.

    test_quality_study.py BUILD_DIR
"""
import os
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import quality_study  # noqa: E402

build = os.path.abspath(sys.argv[1])
tmp = tempfile.mkdtemp(prefix="hs_quality_smoke_")
rng = np.random.default_rng(3)
strands = []
for _ in range(300):  # a ball of short wavy strands around the origin (z-up), radius 0.3
    root = rng.normal(size=3)
    root *= 0.2 / np.linalg.norm(root)
    out = root / np.linalg.norm(root)
    t = np.linspace(0, 1, 8)[:, None]
    strands.append(root + 0.1 * t * out + 0.01 * np.sin(6 * t) * rng.normal(size=3))
hair = os.path.join(tmp, "ball.hair")
quality_study.write_hair(hair, strands, 0.004, 0.5)

cmd = [sys.executable, os.path.join(ROOT, "scripts", "quality_study.py"), "--quick", "--hair", hair, "--up", "z",
       "--no-cycles", "--build", build, "--out", os.path.join(tmp, "study")]
failures = []
for run in (1, 2):
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    last = (r.stdout.strip().splitlines() or [""])[-1]
    print(f"run {run}: status {r.returncode}: {last}")
    if r.returncode != 0:
        print(r.stdout[-3000:], r.stderr[-3000:])
        sys.exit(1)
    if run == 2 and "(0 eval calls run" not in last:
        failures.append("the second run computed again instead of reading the cache")
docs = os.path.join(tmp, "study", "docs")
doc = open(os.path.join(docs, "QUALITY.md")).read()
for heading in ("## The paper's Figure 5", "### Receivers at segment midpoints", "### Receivers on strands left out",
                "## Error against resolution", "## Error against K", "## Error against memory", "## Temporal stability"):
    if heading not in doc:
        failures.append(f"QUALITY.md lacks '{heading}'")
for f in ("quality_figure5.svg", "quality_error_vs_resolution.svg", "quality_error_vs_k.svg", "quality_pareto.svg"):
    path = os.path.join(docs, f)
    if not (os.path.exists(path) and open(path).read().rstrip().endswith("</svg>")):
        failures.append(f"{f} missing or incomplete")
if "| `dc` |" not in doc or "| `exact` |" in doc.split("## Temporal")[0].split("### Receivers at")[1].split("###")[0]:
    failures.append("the main table should list dc (and not exact against itself)")
for f in failures:
    print("FAIL " + f)
print("passed" if not failures else f"FAILED: {len(failures)}")
sys.exit(1 if failures else 0)
