"""Exported pilots on this machine: file size, activation memory and time per inference.

    python benchmarks/export_inference.py [--pilot dive]

Times one observation at a time (as a flight controller calls it): numpy (agilequad.deploy),
onnxruntime (one thread) and the C header compiled with ``cc -O2``. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import git_rev, machine  # noqa: E402

import agilequad  # noqa: E402
from agilequad.deploy import NumpyPilot  # noqa: E402
from agilequad.export import export_pilot, policy_arrays  # noqa: E402

LOG = Path(__file__).resolve().parents[1] / "docs" / "export_inference.json"

C_TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "policy.h"
int main(void) {
    float obs[AGILEQUAD_OBS_DIM] = {0}, thrusts[AGILEQUAD_ACT_DIM];
    const int n = 200000;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int k = 0; k < n; ++k) { obs[k % AGILEQUAD_OBS_DIM] += 1e-6f; agilequad_policy(obs, thrusts); }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("%.3f %f\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / n / 1000.0, thrusts[0]);
    return 0;
}
"""


def per_call_us(fn, obs, repeats=20000) -> float:
    for _ in range(200):
        fn(obs)
    t0 = time.perf_counter()
    for _ in range(repeats):
        fn(obs)
    return (time.perf_counter() - t0) / repeats * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pilot", default="dive")
    parser.add_argument("--no-write", action="store_true", help="print only; do not update docs/export_inference.json")
    args = parser.parse_args()
    import onnxruntime as ort

    pilot = agilequad.load_pilot(args.pilot)
    arrays = policy_arrays(pilot)
    widths = [arrays["w0"].shape[1]] + [arrays[f"w{k}"].shape[0] for k in range(int(arrays["n_layers"]))]
    params = sum(arrays[f"w{k}"].size + arrays[f"b{k}"].size for k in range(int(arrays["n_layers"])))
    obs = np.zeros((1, pilot.obs_dim), np.float32)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        files = {fmt: export_pilot(pilot, fmt, folder / f"p.{suffix}") for fmt, suffix in
                 (("npz", "npz"), ("onnx", "onnx"), ("c", "h"))}  # fmt: skip
        numpy_pilot = NumpyPilot.load(files["npz"])
        options = ort.SessionOptions()
        options.intra_op_num_threads = options.inter_op_num_threads = 1
        session = ort.InferenceSession(str(files["onnx"]), options)
        (folder / "policy.h").write_bytes(files["c"].read_bytes())
        (folder / "timer.c").write_text(C_TIMER)
        subprocess.run(
            ["cc", "-std=c99", "-O2", "-o", str(folder / "timer"), str(folder / "timer.c"), "-lm"], check=True
        )
        c_us = float(
            subprocess.run([str(folder / "timer")], capture_output=True, text=True, check=True).stdout.split()[0]
        )
        rows = [
            ("npz + agilequad.deploy (numpy)", files["npz"].stat().st_size, per_call_us(numpy_pilot, obs)),
            (
                "ONNX (onnxruntime, 1 thread)",
                files["onnx"].stat().st_size,
                per_call_us(lambda o: session.run(None, {"observation": o}), obs),  # its one output
            ),  # fmt: skip
            ("C99 header (cc -O2)", files["c"].stat().st_size, c_us),
        ]
    activations = 2 * max(widths) * 4
    print(f"pilot: {args.pilot}; layers {' -> '.join(map(str, widths))}; {params:,} parameters "
          f"({params * 4 / 1024:.0f} KiB as float32); activations: two buffers of {max(widths)} floats = {activations} bytes")  # fmt: skip
    print("| format | file size | time per inference (one observation) |")
    print("| --- | --- | --- |")
    for name, size, us in rows:
        print(f"| {name} | {size / 1024:.0f} KiB | {us:.1f} µs |")
    print(
        f"\nMachine: {platform.machine()}, {platform.processor() or 'CPU'}, Python {sys.version.split()[0]}; nothing else running."
    )
    if not args.no_write:  # scripts/doc_figures.py writes docs/deployment.md's table from it
        log = json.loads(LOG.read_text()) if LOG.exists() else {}
        log[args.pilot] = {"layers": widths, "parameters": params, "date": time.strftime("%Y-%m-%d"),
                           "machine": machine(), "commit": git_rev(),
                           "rows": [{"format": name, "bytes": size, "us": us} for name, size, us in rows]}  # fmt: skip
        LOG.write_text(json.dumps(log, indent=1) + "\n")
        print(f"wrote {LOG}")


if __name__ == "__main__":
    main()
