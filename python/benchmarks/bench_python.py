"""Measures the Python module and writes docs/results/python.md:

1. Backend.distance_batch(a, b) on 10^6 pairs from numpy against the same batch called from C++
   (capwatch_python_batch_bench: DistanceBackend::distance_batch alone), median of --repeats;
2. `import capwatch` in a fresh interpreter (and with numpy already imported), median of 7;
3. an experiment (default data/experiments/paper.ini) as a Dask sweep on a two-worker LocalCluster
   (worker processes, one thread each, --shards shards) against one process with one and with two
   threads, and whether the merged folder equals the single run (timings aside).

    PYTHONPATH=build/python /usr/bin/python3 python/benchmarks/bench_python.py \\
        [--config data/experiments/paper.ini] [--shards 4] [--skip-sweep]

Not a test: numbers depend on the machine and its load.
"""

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import capwatch
import capwatch.dask

ROOT = Path(__file__).resolve().parents[2]
RUN_SPECIFIC = {"latency.csv", "timing.json", "timing.md", "run.txt", "manifest.csv"}


def pairs(n, seed=1):
    rng = np.random.default_rng(seed)
    a = np.hstack([rng.uniform(-1, 1, (n, 6)), rng.uniform(0, 0.1, (n, 1))])
    b = np.hstack([rng.uniform(-1, 1, (n, 6)), rng.uniform(0, 0.1, (n, 1))])
    return a, b


def batch_rows(build, n, repeats):
    a, b = pairs(n)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "rows.f64")
        np.vstack([a, b]).tofile(path)
        for name in ["paper", "exact"]:
            backend = capwatch.Backend(name, guard="off")
            backend.distance_batch(a[:1000], b[:1000])
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                backend.distance_batch(a, b)
                times.append(time.perf_counter() - t0)
            py_s = statistics.median(times)
            result = backend.distance_batch(a, b)
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                backend.distance_batch(a, b, out=result)
                times.append(time.perf_counter() - t0)
            reuse_s = statistics.median(times)
            out = subprocess.run([str(build / "python" / "capwatch_python_batch_bench"), name, path,
                                  str(n), str(repeats)], capture_output=True, text=True, check=True)
            cpp_s = float(out.stdout.split()[0])
            rows.append((name, py_s, reuse_s, cpp_s))
    return rows


def import_times(env):
    def median_of(code):
        times = []
        for _ in range(7):
            out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                 env=env, check=True)
            times.append(float(out.stdout))
        return statistics.median(times)

    timer = "import time; t = time.perf_counter(); import capwatch; print(time.perf_counter() - t)"
    return median_of(timer), median_of("import numpy; " + timer)


def folder(path):
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(Path(path).rglob("*"))
            if p.is_file() and p.name not in RUN_SPECIFIC}


def differences(one, other):
    """What differs between two folders' deterministic files: per file, for a CSV the number of
    rows and the columns that differ."""
    a, b = folder(one), folder(other)
    out = []
    for name in sorted(set(a) | set(b)):
        if a.get(name) == b.get(name):
            continue
        if name not in a or name not in b or not name.endswith(".csv"):
            out.append(name)
            continue
        ra, rb = a[name].decode().splitlines(), b[name].decode().splitlines()
        header = ra[0].split(",")
        rows, cols = 0, set()
        for x, y in zip(ra[1:], rb[1:]):
            if x != y:
                rows += 1
                cols |= {header[i] for i, (u, v) in enumerate(zip(x.split(","), y.split(",")))
                         if u != v}
        out.append("%s (%d of %d rows differ, in %s)" % (name, rows, len(ra) - 1,
                                                         ", ".join(sorted(cols))))
    return out


def _cpu_s():
    import resource

    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def sweep_rows(config, shards):
    from distributed import Client, LocalCluster

    out = Path(tempfile.mkdtemp(prefix="capwatch-bench-"))
    try:
        timings = {}
        for threads in (1, 2):
            t0, c0 = time.perf_counter(), _cpu_s()
            capwatch.run_experiment(config, out=out / ("single%d" % threads), threads=threads)
            timings["single process, %d thread%s" % (threads, "s" if threads > 1 else "")] = (
                time.perf_counter() - t0, _cpu_s() - c0)
        t0 = time.perf_counter()
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            start_s = time.perf_counter() - t0
            workers0 = client.run(_cpu_s)
            t1, c1 = time.perf_counter(), _cpu_s()
            capwatch.dask.run_experiment(config, client, shards=shards, out=out / "dask",
                                         threads=1, progress=True)
            sweep_s = time.perf_counter() - t1
            workers1 = client.run(_cpu_s)
            cpu_s = _cpu_s() - c1 + sum(workers1[w] - workers0[w] for w in workers1)
        timings["Dask, 2 worker processes x 1 thread, %d shards (cluster start %.1f s apart)"
                % (shards, start_s)] = (sweep_s, cpu_s)
        return timings, {"one thread": differences(out / "single1", out / "dask"),
                         "two threads": differences(out / "single2", out / "dask")}
    finally:
        shutil.rmtree(out, ignore_errors=True)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--pairs", type=int, default=1_000_000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--config", default=str(ROOT / "data/experiments/paper.ini"))
    p.add_argument("--shards", type=int, default=4)
    p.add_argument("--skip-sweep", action="store_true")
    p.add_argument("--build", default=str(ROOT / "build"))
    p.add_argument("--out", default=str(ROOT / "docs/results/python.md"))
    args = p.parse_args()
    build = Path(args.build)
    env = dict(os.environ, PYTHONPATH=str(build / "python"))
    command = "PYTHONPATH=build/python /usr/bin/python3 python/benchmarks/bench_python.py"
    extra = []
    if args.config != str(ROOT / "data/experiments/paper.ini"):
        extra.append("--config " + os.path.relpath(args.config, ROOT))
    if args.shards != 4:
        extra.append("--shards %d" % args.shards)
    if args.skip_sweep:
        extra.append("--skip-sweep")
    revision = capwatch.build_info()["git_revision"]
    load = os.getloadavg()[0]

    lines = ["# The Python module: batch overhead, import time, Dask sweep", "", "command:", "",
             "```sh", " ".join([command] + extra), "```", "",
             "revision: %s (of the module); load average %.1f at the start, %d cores" % (
                 revision, load, os.cpu_count()), ""]

    batch = batch_rows(build, args.pairs, args.repeats)
    lines += ["## Batch distance of %s pairs from numpy" % format(args.pairs, ","), "",
              "`Backend(name, guard='off').distance_batch(a, b)` with `a`, `b` float64 `(N, 7)` "
              "(seeded uniform pairs in a 2 m cube), returning new arrays and with `out=` (the "
              "arrays of an earlier result overwritten), against `DistanceBackend::distance_batch` "
              "on the same capsules called from C++ into a `std::vector<DistanceResult>` allocated "
              "once (`build/python/capwatch_python_batch_bench`); median of %d runs each, wall "
              "time. New arrays cost the first touch of their pages (~100 bytes per pair)."
              % args.repeats, "",
              "| backend | Python, new arrays, s | Python, `out=`, s | C++, s | new / C++ | "
              "`out=` / C++ |", "|---|---|---|---|---|---|"]
    for name, py_s, reuse_s, cpp_s in batch:
        lines.append("| %s | %.3f | %.3f | %.3f | %.2f | %.2f |" % (
            name, py_s, reuse_s, cpp_s, py_s / cpp_s, reuse_s / cpp_s))
    lines.append("")

    cold, warm = import_times(env)
    lines += ["## `import capwatch`", "",
              "A fresh `/usr/bin/python3 -c` each time, median of 7, wall time.", "",
              "| | s |", "|---|---|",
              "| `import capwatch` | %.3f |" % cold,
              "| `import capwatch` after `import numpy` | %.3f |" % warm, ""]

    if not args.skip_sweep:
        sweep_load = os.getloadavg()
        timings, diffs = sweep_rows(args.config, args.shards)
        lines += ["## Experiment sweep: `%s`" % os.path.relpath(args.config, ROOT), "",
                  "Wall time of `capwatch.run_experiment` in this process and of "
                  "`capwatch.dask.run_experiment` on a `LocalCluster` (excluding its start), and "
                  "the CPU time they used (user + system; for Dask the client's and both "
                  "workers'). Every shard repeats the run's fixed work (the cell's candidate "
                  "pruning, the latency cycles' watchdog history, its own reports), so on one "
                  "machine shards cost CPU that threads do not; wall time on a machine shared "
                  "with other jobs follows the load (load average %.1f at the start of the "
                  "sweeps, %.1f at the end)." % (sweep_load[0], os.getloadavg()[0]), "",
                  "| run | wall s | CPU s |", "|---|---|---|"]
        for k, (wall, cpu) in timings.items():
            lines.append("| %s | %.1f | %.1f |" % (k, wall, cpu))
        lines += ["", "The merged Dask folder against each single run, every file but latency.csv, "
                  "timing.*, run.txt and manifest.csv:", ""]
        for run, diff in diffs.items():
            lines.append("- single run, %s: %s" % (
                run, "byte-identical" if not diff else "differs in " + "; ".join(diff)))
        lines.append("")
    Path(args.out).write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
