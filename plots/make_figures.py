#!/usr/bin/env python3
"""Regenerates every figure of a `capwatch experiment` results folder.

usage: python3 plots/make_figures.py RESULTS_DIR [--out DIR]

Reads the CSV files the experiment wrote (distances.csv, latency.csv, kappa_trajectory.csv,
streaks.csv, watchdog.csv, config.ini) and writes, into --out (default RESULTS_DIR/figures):
  latency.png     latency distribution per backend: ns per pair and us per watchdog cycle
  error_cdf.png   CDF of |distance - reference| per paper case group and backend
  kappa_time.png  Figure 6: kappa_inf of the candidate pairs along one trajectory over time
  streaks.png     histogram of above-limit streak lengths along trajectories (m and mm)
  lead_time.png   histogram of the watchdog's warning lead time per backend and criterion
A figure whose data the experiment did not produce is drawn as an empty panel saying so, so that
the set of files is always the same.
"""
import argparse
import configparser
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only; no display on a build machine
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

CASE_GROUPS = {"A (1)": {1}, "B (2,3,4,7)": {2, 3, 4, 7}, "C (5,6,8,9)": {5, 6, 8, 9}}
# |err| below this is drawn at this value: a log axis cannot show an exact zero.
ERROR_FLOOR_M = 1e-18


def read_rows(path):
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def read_config(results):
    parser = configparser.ConfigParser(comment_prefixes=("#",), inline_comment_prefixes=None)
    parser.read(os.path.join(results, "config.ini"))
    return parser


def empty(ax, message):
    ax.text(0.5, 0.5, message, ha="center", va="center", transform=ax.transAxes)
    ax.set_xticks([])
    ax.set_yticks([])


def ecdf(ax, values, label):
    v = np.sort(np.asarray(values, dtype=float))
    if v.size == 0:
        return
    ax.step(v, np.arange(1, v.size + 1) / v.size, where="post", label=f"{label} (n={v.size})")


def latency_figure(results, out):
    rows = read_rows(os.path.join(results, "latency.csv"))
    fig, (ax_pair, ax_cycle) = plt.subplots(1, 2, figsize=(12, 4.5))
    pair, cycle = {}, {}
    for r in rows:
        if r["kind"] == "cycle":
            cycle.setdefault(r["backend"], []).append(float(r["ns"]) / 1e3)
        elif r["kind"] != "timer":
            pair.setdefault(r["backend"], []).append(float(r["ns"]))
    for ax, data, unit, title in ((ax_pair, pair, "ns per pair", "distance / intersects call"),
                                  (ax_cycle, cycle, "us per cycle", "watchdog cycle of the cell")):
        if not data:
            empty(ax, "no latency measured")
            continue
        for backend, values in data.items():
            ecdf(ax, values, backend)
        ax.set_xscale("log")
        ax.set_xlabel(unit)
        ax.set_ylabel("fraction of calls <= x")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Latency per backend (one thread, warm, each call timed with steady_clock)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "latency.png"), dpi=110)
    plt.close(fig)


def error_cdf_figure(results, out, config):
    rows = read_rows(os.path.join(results, "distances.csv"))
    backends = [b for b in config.get("experiment", "backends", fallback="").split(",")
                if b and b != "reference"]
    fig, axes = plt.subplots(1, len(CASE_GROUPS), figsize=(15, 4.5), sharey=True)
    for ax, (group, ids) in zip(axes, CASE_GROUPS.items()):
        errors = {b: [] for b in backends}
        for r in rows:
            if int(r["case"]) not in ids:
                continue
            ref = float(r["reference_m"])
            for b in backends:
                d = float(r[f"{b}:distance_m"])
                if not math.isnan(d) and not math.isnan(ref):
                    errors[b].append(max(abs(d - ref), ERROR_FLOOR_M))
        if not any(errors.values()):
            empty(ax, f"case {group}: no pairs")
            continue
        for b in backends:
            ecdf(ax, errors[b], b)
        ax.set_xscale("log")
        ax.set_xlabel("|distance - reference| (m)")
        ax.set_title(f"paper case {group}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("fraction of answered pairs <= x")
    fig.suptitle("Error CDF against the quad-precision reference, by the pair's paper case "
                 f"(floor {ERROR_FLOOR_M:g} m)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "error_cdf.png"), dpi=110)
    plt.close(fig)


def kappa_figure(results, out, config):
    rows = read_rows(os.path.join(results, "kappa_trajectory.csv"))
    kappa_max = config.getfloat("experiment", "kappa_max", fallback=1e6)
    fig, ax = plt.subplots(figsize=(12, 5))
    if not rows:
        empty(ax, "no trajectory sweep")
    else:
        series = {}
        for r in rows:
            series.setdefault(r["pair"], ([], []))
            series[r["pair"]][0].append(float(r["t_s"]))
            series[r["pair"]][1].append(float(r["kappa_si"]))
        singular = [p for p, (_, k) in series.items() if all(math.isinf(v) for v in k)]
        moving = {p: s for p, s in series.items() if p not in singular}
        for pair, (t, k) in moving.items():
            k = np.asarray(k)
            finite = np.where(np.isinf(k), np.nan, k)
            ax.plot(t, finite, lw=0.8, label=pair)
            inf_t = np.asarray(t)[np.isinf(k)]
            if inf_t.size:
                ax.plot(inf_t, np.full(inf_t.size, kappa_max * 10), "kx", ms=3)
        ax.axhline(kappa_max, color="red", ls="--", lw=1, label=f"limit {kappa_max:g}")
        ax.set_yscale("log")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("kappa_inf(A) (SI units)")
        trajectory = rows[0]["trajectory"]
        ax.set_title(f"Figure 6 reproduced: kappa of {len(moving)} candidate pairs along trajectory "
                     f"{trajectory}; {len(singular)} pairs singular in every cycle (not drawn)")
        ax.grid(True, which="both", alpha=0.3)
        if len(moving) <= 24:
            ax.legend(fontsize=6, ncol=3)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "kappa_time.png"), dpi=110)
    plt.close(fig)


def streak_figure(results, out):
    rows = read_rows(os.path.join(results, "streaks.csv"))
    fig, ax = plt.subplots(figsize=(9, 4.5))
    if not rows:
        empty(ax, "no above-limit streaks (or no trajectory sweep)")
    else:
        longest = max(int(r["length"]) for r in rows)
        bins = np.unique(np.logspace(0, math.log10(longest + 1), 30).astype(int))
        for unit, label in (("si", "kappa in m (SI)"), ("mm", "kappa in mm")):
            lengths = [int(r["length"]) for r in rows if r["unit"] == unit]
            if lengths:
                ax.hist(lengths, bins=bins, histtype="step", lw=1.5, label=f"{label} ({len(lengths)})")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.axvline(1.5, color="red", ls="--", lw=1, label="paper: one timestamp")
        ax.set_xlabel("streak length (cycles above the limit in a row)")
        ax.set_ylabel("streaks")
        ax.legend()
        ax.grid(True, which="both", alpha=0.3)
    ax.set_title("Above-limit streaks of kappa along trajectories")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "streaks.png"), dpi=110)
    plt.close(fig)


def lead_figure(results, out, config):
    rows = read_rows(os.path.join(results, "watchdog.csv"))
    t_r = config.getfloat("watchdog", "response_time_s", fallback=0.5)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    leads = {}
    for r in rows:
        lead = float(r["lead_time_s"])
        if not math.isnan(lead):
            leads.setdefault(f'{r["backend"]}/{r["criterion"]}/{r["skip_policy"]}', []).append(lead)
    if not leads:
        empty(ax, "no trajectory with both a stop and a contact")
    else:
        everything = np.concatenate([np.asarray(v) for v in leads.values()])
        bins = np.linspace(min(everything.min(), 0.0), everything.max() + 1e-9, 30)
        for label, values in leads.items():
            ax.hist(values, bins=bins, histtype="step", lw=1.5, label=f"{label} ({len(values)})")
        ax.axvline(t_r, color="red", ls="--", lw=1, label=f"t_r = {t_r:g} s")
        ax.axvline(0.0, color="black", lw=0.8)
        ax.set_xlabel("lead time = first contact - first stop (s); < t_r is late, <= 0 missed")
        ax.set_ylabel("trajectories")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
    ax.set_title("Watchdog warning lead time against ground truth")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "lead_time.png"), dpi=110)
    plt.close(fig)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", help="a capwatch experiment output folder")
    parser.add_argument("--out", help="figure folder (default RESULTS/figures)")
    args = parser.parse_args(argv)
    if not os.path.exists(os.path.join(args.results, "config.ini")):
        print(f"make_figures: {args.results}: not an experiment folder (no config.ini)", file=sys.stderr)
        return 2
    out = args.out or os.path.join(args.results, "figures")
    os.makedirs(out, exist_ok=True)
    config = read_config(args.results)
    latency_figure(args.results, out)
    error_cdf_figure(args.results, out, config)
    kappa_figure(args.results, out, config)
    streak_figure(args.results, out)
    lead_figure(args.results, out, config)
    print(f"wrote {out}/{{latency,error_cdf,kappa_time,streaks,lead_time}}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
