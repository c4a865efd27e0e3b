#!/usr/bin/env python3
"""Regenerates every figure of a `capwatch experiment` results folder.

usage: python3 plots/make_figures.py RESULTS_DIR [--out DIR]

Reads the CSV files the experiment wrote (distances.csv, latency.csv, kappa_trajectory.csv,
streaks.csv, watchdog.csv, config.ini) and writes, into --out (default RESULTS_DIR/figures):
  latency.png      latency distribution per backend: ns per pair and us per watchdog cycle
  error_cdf.png    CDF of |distance - reference| per backend: one panel per paper case group (columns)
                   and per source of the pairs (rows: the adversarial pair sets pooled; the cell's
                   random configurations and grid pooled)
  kappa_time.png   Figure 6: kappa_inf of the candidate pairs along one trajectory over time
  streaks.png      above-limit streaks by length bin, kappa in m beside kappa in mm, moving pairs
                   and degenerate pairs (singular in every cycle) in separate panels
  lead_time.png    the watchdog's warning lead time: one panel per backend and criterion, one
                   series per skip policy
  case_regions.png the paper solver's signed error over the (mu_n, mu_m) plane with the nine regions
                   of its decision tree, each labelled with the case the C++ backend reported
                   (distances.csv: case, mu_n, mu_m, paper:distance_m, reference_m)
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


def ecdf(ax, values, label, color=None):
    v = np.sort(np.asarray(values, dtype=float))
    if v.size == 0:
        return
    ax.step(v, np.arange(1, v.size + 1) / v.size, where="post", label=f"{label} (n={v.size})",
            color=color)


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


# The two sources of distances.csv rows that error_cdf.png keeps apart (the sweep column).
ERROR_SOURCES = (("pairs", {"pairs"}, "adversarial pair sets"),
                 ("cell", {"configurations", "grid"}, "cell: random configurations + grid"))


def error_cdf_figure(results, out, config):
    rows = read_rows(os.path.join(results, "distances.csv"))
    backends = [b for b in config.get("experiment", "backends", fallback="").split(",")
                if b and b != "reference"]
    sets = config.get("pairs", "sets", fallback="")
    fig, axes = plt.subplots(len(ERROR_SOURCES), len(CASE_GROUPS), figsize=(15, 8.5), sharey=True,
                             squeeze=False)
    for row_axes, (_, sweeps, source) in zip(axes, ERROR_SOURCES):
        for ax, (group, ids) in zip(row_axes, CASE_GROUPS.items()):
            errors = {b: [] for b in backends}
            for r in rows:
                if r["sweep"] not in sweeps or int(r["case"]) not in ids:
                    continue
                ref = float(r["reference_m"])
                for b in backends:
                    d = float(r[f"{b}:distance_m"])
                    if not math.isnan(d) and not math.isnan(ref):
                        errors[b].append(max(abs(d - ref), ERROR_FLOOR_M))
            if not any(errors.values()):
                empty(ax, f"{source}, case {group}: no pairs")
                continue
            for k, b in enumerate(backends):  # one colour per backend in every panel
                ecdf(ax, errors[b], b, color=f"C{k % 10}")
            ax.set_xscale("log")
            ax.set_xlabel("|distance - reference| (m)")
            ax.set_title(f"{source}: paper case {group}", fontsize=10)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7, loc="lower right")
        row_axes[0].set_ylabel("fraction of answered pairs <= x")
    fig.suptitle("Error CDF against the quad-precision reference, by the pair's paper case (answered "
                 f"pairs only; |err| below {ERROR_FLOOR_M:g} m drawn at {ERROR_FLOOR_M:g} m)\ntop: the "
                 f"pair sets pooled ({sets.replace(',', ', ') or 'none'}); bottom: the cell's random "
                 "configurations and grid pooled", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "error_cdf.png"), dpi=110)
    plt.close(fig)


# The decision tree's classes of mu: [0, 1], below 0, above 1. The figure's axes compress |mu| far
# from [0, 1] logarithmically so that all nine regions show.
def mu_forward(mu):
    mu = np.asarray(mu, dtype=float)
    low = -1 - np.log10(np.maximum(-mu, 1.0))
    high = 2 + np.log10(np.maximum(mu, 2.0) / 2)
    return np.where(mu < -1, low, np.where(mu > 2, high, mu))


def mu_inverse(x):
    x = np.asarray(x, dtype=float)
    return np.where(x < -1, -np.power(10.0, -1 - x), np.where(x > 2, 2 * np.power(10.0, x - 2), x))


def case_region_figure(results, out, config):
    """The paper solver's signed error over (mu_n, mu_m). The case written in each region is the case
    the C++ backend reported for the points in it (distances.csv), not computed here."""
    rows = read_rows(os.path.join(results, "distances.csv"))
    tolerance = config.getfloat("metrics", "tolerance_m", fallback=1e-12)
    fig, ax = plt.subplots(figsize=(10, 8.5))
    have = rows and "mu_n" in rows[0] and "paper:distance_m" in rows[0]
    if not have:
        empty(ax, "no paper distances with mu_n, mu_m in distances.csv")
    else:
        mu_n, mu_m, err, reported = [], [], [], {}
        for r in rows:
            d, ref = float(r["paper:distance_m"]), float(r["reference_m"])
            a, b = float(r["mu_n"]), float(r["mu_m"])
            if math.isnan(d) or math.isnan(ref) or math.isnan(a) or math.isnan(b):
                continue
            mu_n.append(a)
            mu_m.append(b)
            err.append(d - ref)
            reported.setdefault(int(r["case"]), []).append((a, b, d - ref))
        mu_n, mu_m, err = np.asarray(mu_n), np.asarray(mu_m), np.asarray(err)
        x, y = mu_forward(mu_n), mu_forward(mu_m)
        exact = np.abs(err) <= tolerance
        for mask, colour, label in ((exact, "0.7", f"|err| <= {tolerance:g} m"),
                                    (err < -tolerance, "tab:blue", "under-estimate (false-alarm side)"),
                                    (err > tolerance, "tab:red", "over-estimate (unsafe side)")):
            size = np.where(mask, 4 + 30 * np.clip(np.log10(np.abs(err) + 1e-18) + 18, 0, 18) / 18, 0)
            ax.scatter(x[mask], y[mask], s=size[mask], c=colour, alpha=0.5, lw=0, label=
                       f"{label} ({int(mask.sum())})", rasterized=True)
        for edge in (0.0, 1.0):
            ax.axvline(edge, color="black", lw=1)
            ax.axhline(edge, color="black", lw=1)
        # Each reported case is written at the median position of its own points: a case drawn
        # outside the region its label claims would show a disagreement between tree and picture.
        for case, points in sorted(reported.items()):
            p = np.asarray(points)
            worst = p[np.argmax(np.abs(p[:, 2])), 2]
            ax.text(float(np.median(mu_forward(p[:, 0]))), float(np.median(mu_forward(p[:, 1]))),
                    f"case {case}\nn = {len(p)}\nworst {worst:+.2g} m", ha="center", va="center",
                    fontsize=9, bbox=dict(boxstyle="round", fc="white", alpha=0.8))
        ticks = np.array([-100, -10, -1, 0, 0.5, 1, 2, 20, 200])
        for setter, lim in ((ax.set_xticks, ax.set_xlim), (ax.set_yticks, ax.set_ylim)):
            setter(mu_forward(ticks), [f"{t:g}" for t in ticks])
            lim(-3.2, 5.0)
        ax.set_xlabel("mu_n (parameter on line n of segment a; |mu| beyond [-1, 2] log-compressed)")
        ax.set_ylabel("mu_m (parameter on line m of segment b)")
        ax.legend(loc="upper left", fontsize=8, markerscale=2)
        outside = int(np.sum((np.abs(x) > 5) | (np.abs(y) > 5)))
        ax.set_title("The paper solver's signed error (paper - reference) over the decision tree's "
                     f"nine regions\n(every answered pair of distances.csv; marker size ~ log |err|; "
                     f"{outside} points beyond the axes)", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "case_regions.png"), dpi=110)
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


# The length bins of the streaks table (stats::streak_bin_labels in C++): lower bounds.
STREAK_BINS = ((1, "1"), (2, "2"), (3, "3-4"), (5, "5-9"), (10, "10-99"), (100, "100-999"),
               (1000, ">=1000"))


def streak_bin(length):
    return max(i for i, (lo, _) in enumerate(STREAK_BINS) if length >= lo)


def streak_figure(results, out):
    rows = read_rows(os.path.join(results, "streaks.csv"))
    kinds = (("moving", "moving pairs"), ("degenerate", "degenerate pairs (singular in every cycle)"))
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8), sharey=True)
    width = 0.4
    for ax, (kind, title) in zip(axes, kinds):
        picked = [r for r in rows if r.get("pair_kind", "moving") == kind]
        if not picked:
            empty(ax, f"no above-limit streaks of {title}")
            ax.set_title(title)
            continue
        for offset, (unit, label, hatch) in ((-width / 2, ("si", "kappa in m (SI)", "")),
                                             (width / 2, ("mm", "kappa in mm", "//"))):
            counts = np.zeros(len(STREAK_BINS))
            for r in picked:
                if r["unit"] == unit:
                    counts[streak_bin(int(r["length"]))] += 1
            bars = ax.bar(np.arange(len(STREAK_BINS)) + offset, counts, width, hatch=hatch,
                          edgecolor="black", label=f"{label} ({int(counts.sum())} streaks)")
            ax.bar_label(bars, labels=[f"{int(c)}" if c else "" for c in counts], fontsize=7)
        ax.set_yscale("symlog", linthresh=1)
        ax.set_xticks(np.arange(len(STREAK_BINS)), [label for _, label in STREAK_BINS])
        ax.set_xlabel("streak length (cycles above the limit in a row); paper: 1 at most")
        ax.set_title(title)
        ax.legend(fontsize=8)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].set_ylabel("streaks")
    top = max(ax.get_ylim()[1] for ax in axes)
    axes[0].set_ylim(0, top * 3)  # room for the count labels on a log axis (shared by both panels)
    fig.suptitle("Above-limit streaks of kappa along trajectories")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "streaks.png"), dpi=110)
    plt.close(fig)


def lead_figure(results, out, config):
    rows = read_rows(os.path.join(results, "watchdog.csv"))
    t_r = config.getfloat("watchdog", "response_time_s", fallback=0.5)
    leads = {}
    for r in rows:
        lead = float(r["lead_time_s"])
        if not math.isnan(lead):
            panel = leads.setdefault((r["backend"], r["criterion"]), {})
            panel.setdefault(r["skip_policy"], []).append(lead)
    if not leads:
        fig, ax = plt.subplots(figsize=(9, 4.5))
        empty(ax, "no trajectory with both a stop and a contact")
        ax.set_title("Watchdog warning lead time against ground truth")
    else:
        backends = sorted({b for b, _ in leads})
        criteria = sorted({c for _, c in leads})
        fig, axes = plt.subplots(len(criteria), len(backends), figsize=(3.6 * len(backends) + 1,
                                 3.0 * len(criteria) + 1), sharex=True, sharey=True, squeeze=False)
        everything = np.concatenate([np.asarray(v) for p in leads.values() for v in p.values()])
        bins = np.linspace(min(everything.min(), 0.0), everything.max() + 1e-9, 30)
        for i, criterion in enumerate(criteria):
            for j, backend in enumerate(backends):
                ax = axes[i][j]
                # Identical series (a backend that never skips) stay visible: wide solid under
                # narrow dashed under dotted.
                series = sorted(leads.get((backend, criterion), {}).items())
                for k, (policy, values) in enumerate(series):
                    ax.hist(values, bins=bins, histtype="step", lw=3.0 - k, ls=("-", "--", ":")[k % 3],
                            label=f"{policy} ({len(values)})")
                ax.axvline(t_r, color="red", ls="--", lw=1)
                ax.axvline(0.0, color="black", lw=0.8)
                ax.set_title(f"{backend}, criterion {criterion}", fontsize=9)
                ax.grid(True, alpha=0.3)
                if ax.get_legend_handles_labels()[0]:
                    ax.legend(fontsize=7, title="skip policy", title_fontsize=7)
                if i == len(criteria) - 1:
                    ax.set_xlabel("lead time (s)")
                if j == 0:
                    ax.set_ylabel("trajectories")
        fig.suptitle(f"Watchdog warning lead time = first contact - first stop\n(red: t_r = {t_r:g} s; "
                     "< t_r is late; trajectories with a contact and a stop)", fontsize=10)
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
    case_region_figure(args.results, out, config)
    print(f"wrote {out}/{{latency,error_cdf,kappa_time,streaks,lead_time,case_regions}}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
