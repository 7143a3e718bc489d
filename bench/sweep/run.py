#!/usr/bin/env python3
"""Throughput of `origami sweep`: every shared pattern x 4 stiffness sets x 2 fold percents
(37 x 8 = 296 runs).

    python3 bench/sweep/run.py [--origami target/release/origami] [--steps 2000]

Runs the sweep with --jobs = the cores, then with --jobs 1, and prints a Markdown table:
runs per second, CPU utilisation ((user + system CPU time of the sweep) / (wall time x
cores)), and the per-run overhead (a run's whole time, `run_seconds`: reading, meshing,
model, solve, writing; minus the solver's `seconds`) against the solver time. It then times
one `origami fold` process per run for the first 40 runs, as a shell loop would, to show a
process's own start-up cost beside the in-process overhead. The table goes into BENCHMARKS.md
("Sweeps"); nothing here asserts a speed.
"""

import argparse
import json
import os
import resource
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SHARED = (ROOT / ".." / "shared" / "patterns").resolve()

# Four stiffness sets: axial EA 20 (the default) or 60 x fold stiffness 0.7 (the default) or 2.
GRID = {"percent": [50, 100], "axial-stiffness": [20, 60], "fold-stiffness": [0.7, 2]}


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_sweep(origami, manifest, out, jobs):
    cpu0, t0 = children_cpu(), time.perf_counter()
    subprocess.run(
        [origami, "sweep", str(manifest), "--out", str(out), "--jobs", str(jobs)],
        check=True,
        stderr=subprocess.DEVNULL,
    )
    wall = time.perf_counter() - t0
    cpu = children_cpu() - cpu0
    lines = [json.loads(l) for l in open(out / "results.jsonl")]
    return wall, cpu, lines


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--origami", default=str(ROOT / "target" / "release" / "origami"))
    ap.add_argument("--steps", type=int, default=2000)
    a = ap.parse_args()
    cores = os.cpu_count() or 1
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        (d / "patterns").symlink_to(SHARED)
        manifest = d / "manifest.json"
        manifest.write_text(
            json.dumps(
                {
                    "inputs": [
                        "patterns/origami-simulator/*/*.svg",
                        "patterns/origami-simulator/*/*.fold",
                        "patterns/fold-spec/*.fold",
                    ],
                    "grid": GRID,
                    "options": {"steps": a.steps, "solver": "cpu"},
                    "outputs": ["fold"],
                }
            )
        )
        rows = []
        for jobs in (cores, 1):
            wall, cpu, lines = run_sweep(a.origami, manifest, d / f"out-{jobs}", jobs)
            ok = [l for l in lines if l["error"] is None]
            solver = sum(l["seconds"] for l in ok)
            whole = sum(l["run_seconds"] for l in ok)
            over = [l["run_seconds"] - l["seconds"] for l in ok]
            rows.append(
                {
                    "jobs": jobs,
                    "runs": len(lines),
                    "failed": len(lines) - len(ok),
                    "wall": wall,
                    "runs_per_s": len(lines) / wall,
                    "cpu_util": cpu / (wall * cores),
                    "solver_s": solver,
                    "run_s": whole,
                    "overhead_mean_ms": 1e3 * statistics.mean(over),
                    "overhead_median_ms": 1e3 * statistics.median(over),
                    "overhead_share": (whole - solver) / whole,
                    "nodes": sorted({l["vertices"] for l in ok}),
                }
            )
        # One process per run, as a shell loop over `origami fold` would.
        sample = [l for l in lines if l["error"] is None][:40]
        proc_over = []
        for l in sample:
            args = [a.origami, "fold", str(d / l["input"]), "--json", "--threads", "1"]
            args += ["--steps", str(a.steps), "--solver", "cpu"]
            for k, v in l["params"].items():
                args += [f"--{k}", str(v)]
            t0 = time.perf_counter()
            r = subprocess.run(args, check=True, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            proc_over.append(wall - json.loads(r.stdout)["seconds"])
    print(f"cores: {cores}; steps per run: {a.steps}")
    print("| --jobs | runs | failed | wall s | runs/s | CPU utilisation | solver s (sum) "
          "| run s (sum) | overhead per run, mean / median ms | overhead share |")
    print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        print(f"| {r['jobs']} | {r['runs']} | {r['failed']} | {r['wall']:.2f} | "
              f"{r['runs_per_s']:.1f} | {100 * r['cpu_util']:.0f} % | {r['solver_s']:.2f} | "
              f"{r['run_s']:.2f} | {r['overhead_mean_ms']:.2f} / {r['overhead_median_ms']:.2f} | "
              f"{100 * r['overhead_share']:.1f} % |")
    print(f"mesh sizes (vertices): {rows[0]['nodes'][0]} … {rows[0]['nodes'][-1]}")
    print(f"one `origami fold` process per run (the first {len(proc_over)} runs): overhead (wall − solver seconds) mean "
          f"{1e3 * statistics.mean(proc_over):.2f} ms, median "
          f"{1e3 * statistics.median(proc_over):.2f} ms")


if __name__ == "__main__":
    main()
