#!/usr/bin/env python3
"""The tables and the scaling figure of one `scripts/bench.sh` run.

usage: python3 plots/bench_tables.py RESULTS_DIR --revision R --command C --markdown FILE
                                     [--figure FILE]

Reads the Google Benchmark JSON files capwatch_bench_distance.json, capwatch_bench_cycle.json and
capwatch_bench_kinematics.json of RESULTS_DIR, and evaluate.json (the wall times of the evaluate
job) where bench.sh wrote it, and writes one Markdown file: distance per call and per batch, the
watchdog cycle, configuration batches, the scaling over generated cells, the evaluate job and FK.
Every ratio is computed from these files, i.e. from one run. --figure draws the cycle p50 against
the number of pairs per backend (log-log).
"""
import argparse
import json
import os
import statistics
import sys

# The one writer of docs/results pages.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts", "lib"))
import results_page  # noqa: E402


def load(results, name):
    path = os.path.join(results, name + ".json")
    if not os.path.exists(path):
        return {}, {}
    with open(path) as f:
        data = json.load(f)
    rows = {}
    for b in data.get("benchmarks", []):
        if b.get("run_type", "iteration") != "iteration":
            continue
        rows[b["name"]] = b
    return rows, data.get("context", {})


def ns(b):
    """CPU time per iteration in ns (on a shared machine wall time also counts other processes)."""
    scale = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}[b.get("time_unit", "ns")]
    return b["cpu_time"] * scale


def fmt(v, digits=3):
    if v is None:
        return "—"
    if v >= 100:
        return f"{v:,.0f}"
    return f"{v:.{digits}g}"


def ratio(a, b):
    return None if a is None or b is None or b == 0 else a / b


def table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("results")
    ap.add_argument("--revision", required=True)
    ap.add_argument("--command", required=True)
    ap.add_argument("--markdown", required=True)
    ap.add_argument("--figure")
    a = ap.parse_args()
    dist, dctx = load(a.results, "capwatch_bench_distance")
    cyc, cctx = load(a.results, "capwatch_bench_cycle")
    kin, _ = load(a.results, "capwatch_bench_kinematics")
    if not dist and not cyc:
        sys.exit("bench_tables: no benchmark JSON in " + a.results)
    ctx = cctx or dctx
    page_head = results_page.head("Benchmarks: distance, cycle, configuration batches, scaling",
                                  a.command, a.revision)
    md = [f"machine: {ctx.get('num_cpus', '?')} CPUs at {ctx.get('mhz_per_cpu', '?')} MHz, "
          f"load average {ctx.get('load_avg', '?')}; exact's SIMD target "
          f"{ctx.get('exact_simd_target', '?')}. All figures are from this one run.\n"]

    # Distance.
    sets = ["random", "near_parallel", "overlapping"]
    backends = sorted({n.split("/")[1] for n in dist if n.startswith("distance/")})
    fcl = dist.get("distance/fcl/random")
    fcl_ns = ns(fcl) if fcl else None
    rows = []
    for be in backends + sorted({n.split("/")[1] for n in dist
                                 if n.startswith("distance_batch/exact@")}):
        call = [dist.get(f"distance/{be}/{s}") for s in sets]
        batch = [dist.get(f"distance_batch/{be}/{s}") for s in sets]
        if not any(call) and not any(batch):
            continue
        call_ns = [ns(c) if c else None for c in call]
        batch_ns = [b["ns_per_pair"] if b and "ns_per_pair" in b else None for b in batch]
        rows.append([f"`{be}`"] + [fmt(v) for v in call_ns] + [fmt(v) for v in batch_ns] +
                    [fmt(ratio(fcl_ns, call_ns[0])), fmt(ratio(fcl_ns, batch_ns[0]))])
    kernel = [dist.get(f"segment_kernel/exact/{s}") for s in sets]
    if any(kernel):
        kernel_ns = [ns(k) if k else None for k in kernel]
        rows.append(["`exact` kernel alone"] + [fmt(v) for v in kernel_ns] + ["—"] * 3 +
                    [fmt(ratio(fcl_ns, kernel_ns[0])), "—"])
    md.append("## Distance (ns per pair)\n")
    md.append("`distance/<backend>/<set>`: one `distance()` call (CPU time per call); `distance_batch/<backend>/<set>`: "
              "one `signed_distance_batch()` of 4096 pairs (counter `ns_per_pair`, thread CPU "
              "time). The ratios divide `distance/fcl/random` by the random set's figure. "
              "*`exact` kernel alone* (`segment_kernel/exact/<set>`) is the exact method's "
              "arithmetic without the backend interface, the input validation and the result "
              "check that every `distance()` call has: the floor of the per-call figure.\n")
    md.append(table(["backend"] + [f"call {s}" for s in sets] + [f"batch {s}" for s in sets] +
                    ["fcl call / call", "fcl call / batch"], rows))

    # Cycle.
    md.append("## Watchdog cycle of the two-robot cell (ns)\n")
    md.append("`cycle/<backend>/<criterion>/<scope>`: `CellWatchdog::step` along "
              "`collide_s5.csv` (joint checks, FK, every pair, eq. 3), each cycle timed alone. "
              "`inter`: the cross-robot pairs, `all`: every candidate pair.\n")
    rows = []
    base = cyc.get("cycle/fcl/paper/inter")
    for name in sorted(n for n in cyc if n.count("/") == 3 and "@" not in n):
        b = cyc[name]
        rows.append([f"`{name}`", fmt(b.get("pairs")), fmt(b.get("cycle_p50_ns")),
                     fmt(b.get("cycle_p99_ns")),
                     fmt(ratio(base and base.get("cycle_p50_ns"), b.get("cycle_p50_ns")))])
    md.append(table(["benchmark", "pairs", "p50", "p99", "fcl p50 / p50 (inter)"], rows))
    clock = cyc.get("clock/steady_interval")
    if clock:
        md.append(f"Every reading includes the clock's own time: two readings with nothing between "
                  f"them (`clock/steady_interval`) take p50 {fmt(clock.get('interval_p50_ns'))} ns, "
                  f"p99 {fmt(clock.get('interval_p99_ns'))} ns. The ratios are of the readings as "
                  f"they are.\n")

    # Configuration batches.
    md.append("## Configuration batches (ns per configuration)\n")
    md.append("`config_batch/<cell>`: FK of 8 configurations and every cross-robot candidate "
              "pair's exact signed distance in each (counter `ns_per_config`). The ratios divide "
              "the cycle p50 of the same pairs by it: `cycle/exact/paper/inter` (two_irb120) or "
              "`.../inter@<cell>`, and the same cycle with the kernel forced scalar.\n")
    rows = []
    for name in sorted(n for n in cyc if n.startswith("config_batch/")):
        cell = name.split("/", 1)[1]
        b = cyc[name]
        simd = cyc.get("cycle/exact/paper/inter" if cell == "two_irb120"
                       else f"cycle/exact/paper/inter@{cell}")
        scalar = cyc.get(f"cycle/exact@scalar/paper/inter@"
                         f"{'irb120_ring2' if cell == 'two_irb120' else cell}")
        per = b.get("ns_per_config")
        rows.append([f"`{name}`", fmt(b.get("pairs")), fmt(per),
                     fmt(ratio(simd and simd.get("cycle_p50_ns"), per)),
                     fmt(ratio(scalar and scalar.get("cycle_p50_ns"), per))])
    md.append(table(["benchmark", "pairs", "ns_per_config", "cycle p50 / config",
                     "scalar-kernel cycle p50 / config"], rows))

    # Scaling.
    md.append("## Scaling: cycle p50 against the number of pairs (ns)\n")
    md.append("`cycle/<backend>/paper/inter@<cell>` on the generated rings of 2 to 16 IRB 120 "
              "(`data/cells/irb120_ring<n>.ini`, every cross-robot candidate pair); "
              "`exact@scalar` is the kernel forced onto its portable scalar target.\n")
    scaled = ["exact", "exact@scalar", "fcl", "bullet"]
    cells = sorted({n.split("@")[-1] for n in cyc if "/inter@" in n},
                   key=lambda c: int("".join(ch for ch in c if ch.isdigit()) or 0))
    rows, series = [], {be: [] for be in scaled}
    for cell in cells:
        got = {be: cyc.get(f"cycle/{be}/paper/inter@{cell}") for be in scaled}
        pairs = next((g.get("pairs") for g in got.values() if g), None)
        p50 = {be: (g.get("cycle_p50_ns") if g else None) for be, g in got.items()}
        p99 = {be: (g.get("cycle_p99_ns") if g else None) for be, g in got.items()}
        for be in scaled:
            if p50[be] is not None:
                series[be].append((pairs, p50[be]))
        rows.append([cell, fmt(pairs)] + [f"{fmt(p50[be])} / {fmt(p99[be])}" for be in scaled] +
                    [fmt(ratio(p50["fcl"], p50["exact"])), fmt(ratio(p50["bullet"], p50["exact"])),
                     fmt(ratio(p50["exact@scalar"], p50["exact"]))])
    md.append(table(["cell", "pairs"] + [f"{be} p50 / p99" for be in scaled] +
                    ["fcl / exact", "bullet / exact", "exact@scalar / exact"], rows))

    # The evaluate job.
    ev_path = os.path.join(a.results, "evaluate.json")
    if os.path.exists(ev_path):
        with open(ev_path) as f:
            ev = json.load(f)
        walls = sorted(ev["walls_s"])
        md.append("## The offline job: `capwatch evaluate` (s, wall)\n")
        md.append("Trajectory generation, ground truth and replay, start-up and output included, "
                  "each run timed as a whole after one warm-up run, of the command\n\n"
                  f"`{ev['command']}`\n")
        md.append(table(["runs", "fastest", "median", "slowest", "table.md SHA-256"],
                        [[str(len(walls)), f"{walls[0]:.3f}", f"{statistics.median(walls):.3f}",
                          f"{walls[-1]:.3f}", f"`{ev['table_sha256'][:16]}`"]]))

    # FK.
    if kin:
        md.append("## Forward kinematics (ns per call)\n")
        md.append(table(["benchmark", "ns"], [[f"`{n}`", fmt(ns(b))] for n, b in sorted(kin.items())]))

    os.makedirs(os.path.dirname(a.markdown) or ".", exist_ok=True)
    results_page.write(a.markdown, page_head, "\n".join(md))
    if a.figure:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6, 4))
        for be, pts in series.items():
            if pts:
                ax.plot([p for p, _ in pts], [t / 1000 for _, t in pts], marker="o", label=be)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("cross-robot candidate pairs (rings of 2, 4, 8, 16 IRB 120)")
        ax.set_ylabel("watchdog cycle p50 (µs)")
        ax.set_title(f"Cycle time against pairs (revision {a.revision.split()[0]})")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        fig.tight_layout()
        os.makedirs(os.path.dirname(a.figure) or ".", exist_ok=True)
        fig.savefig(a.figure, dpi=120)


if __name__ == "__main__":
    main()
