#!/usr/bin/env python3
"""Tables and figures of the sensitivity suite (data/experiments/sensitivity.ini).

usage: /usr/bin/python3 plots/sensitivity.py RESULTS_DIR [--figures DIR] [--markdown FILE]

Reads streaks.csv, watchdog.csv, kappa_trajectory.csv, config.ini and run.txt of a results folder
of `capwatch experiment` whose trajectory sweep has axes (kappa limit, period, cell, shared bias,
safety distance) and writes:
  --markdown FILE                the tables (default RESULTS_DIR/../sensitivity.md)
  --figures DIR/kappa_time_models.png   Figure 6 under each link-6 model (one panel per cell)
  --figures DIR/sensitivity_verdicts.png  heat map of the verdicts over the grid
Every number in the tables comes from the CSV files; the verdict rules are stated in the tables.
"""
import argparse
import collections
import configparser
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

MODEL_NAMES = {"two_irb120": "flange point", "two_irb120_tool": "tool segment"}
# What the header says of each shipped cell (a cell of another name is named by its file).
MODEL_TEXT = {
    "two_irb120": "*flange point*: `data/cells/two_irb120.ini` (link 6 a sphere at the flange)",
    "two_irb120_tool": "*tool segment*: `data/cells/two_irb120_tool.ini` (link 6 a 0.1 m segment "
                       "along the approach axis)",
}
# The paper's own watchdog: its solver and its criterion.
PAPER_WATCHDOG = ("paper", "paper")


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def num(text):
    return float(text)


def model(cell):
    return MODEL_NAMES.get(cell, cell)


def ms(period):
    return f"{1000 * num(period):g}"


def kap(k):
    """A kappa limit as written in the tables: 1eN for a power of ten, else as the CSV writes it
    (the shortest text that reads back as the same double: no rounding to a look-alike)."""
    v = num(k)
    if v > 0 and 10.0 ** round(math.log10(v)) == v:
        return f"1e{round(math.log10(v))}"
    return k


def word_list(items):
    """`a`, `a` and `b`, `a`, `b` and `c`."""
    quoted = [f"`{x}`" for x in items]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " and " + quoted[-1]


def axis_values(rows, key):
    return sorted({r[key] for r in rows}, key=num) if key != "cell" else sorted({r[key] for r in rows})


def read_provenance(results):
    revision = "unknown"
    with open(os.path.join(results, "config.ini")) as f:
        for line in f:
            if line.startswith("# git revision:"):
                revision = line.split(":", 1)[1].strip()
    run = {}
    with open(os.path.join(results, "run.txt")) as f:
        for line in f:
            k, _, v = line.partition("=")
            run[k.strip()] = v.strip()
    parser = configparser.ConfigParser(comment_prefixes=("#",), inline_comment_prefixes=None)
    parser.read(os.path.join(results, "config.ini"))
    return revision, run, parser


def streak_table(streaks, watchdog, policy):
    """Per (cell, period, kappa, bias): streaks of moving pairs (SI) and of degenerate pairs, and
    the paper backend's skips under one skip policy (each policy replays the same trajectories)."""
    groups = collections.defaultdict(lambda: {"moving": [], "degenerate": 0, "degenerate_pairs": set()})
    for r in streaks:
        if r["unit"] != "si":
            continue
        key = (r["cell"], r["period_s"], r["kappa_max"], r["shared_bias"])
        if r["pair_kind"] == "degenerate":
            groups[key]["degenerate"] += 1
            groups[key]["degenerate_pairs"].add(r["pair"])
        else:
            groups[key]["moving"].append(int(r["length"]))
    skips = collections.defaultdict(lambda: [0, 0, 0, 0])  # skipped, escalated, cycles, longest
    for r in watchdog:
        if ((r["backend"], r["criterion"]) != PAPER_WATCHDOG or num(r["safety_m"]) != 0 or
                r["skip_policy"] != policy):
            continue
        s = skips[(r["cell"], r["period_s"], r["kappa_max"], r["shared_bias"])]
        s[0] += int(r["skipped_pair_cycles"])
        s[1] += int(r["escalated_pair_cycles"])
        s[2] += int(r["cycles"])
        s[3] = max(s[3], int(r["longest_skip_streak"]))
    return groups, skips


def one_timestamp_verdict(g):
    moving = g["moving"]
    if all(n == 1 for n in moving) and g["degenerate"] == 0:
        return "holds"
    if all(n == 1 for n in moving):
        return "moving pairs only"
    return "fails"


def outcome_counts(rows, column):
    c = collections.Counter(r[column] for r in rows)
    return c


def percentile(values, q):
    if not values:
        return float("nan")
    v = sorted(values)
    return v[max(0, math.ceil(q * len(v)) - 1)]


def fmt(v, digits=3):
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}g}"


def markdown(results, out_path, streaks, watchdog, revision, run, parser):
    cells = axis_values(watchdog, "cell")
    periods = axis_values(watchdog, "period_s")
    kappas = axis_values(watchdog, "kappa_max")
    biases = axis_values(watchdog, "shared_bias")
    safeties = axis_values(watchdog, "safety_m")
    policies = sorted({r["skip_policy"] for r in watchdog})
    skip_policy = "previous" if "previous" in policies else policies[0]
    trajectories = parser.get("trajectories", "count", fallback="?")
    duration = parser.get("trajectories", "duration_s", fallback="?")
    # What the rows hold, in the config's order where it has one.
    def in_rows(column, listed):
        present = {r[column] for r in watchdog}
        order = [x.strip() for x in listed.split(",")]
        return [x for x in order if x in present] + sorted(present - set(order))
    backends = in_rows("backend", parser.get("watchdog", "backends", fallback=""))
    criteria = in_rows("criterion", parser.get("watchdog", "criteria", fallback=""))
    response = parser.get("watchdog", "response_time_s", fallback="nan")
    groups, skips = streak_table(streaks, watchdog, skip_policy)
    L = []
    L.append("# Sensitivity of the paper's claims: kappa limit, period, link-6 model, bias, S\n")
    L.append("command (regenerated by the two commands below; the first one's wall time is in run.txt):\n")
    L.append("```sh\n./build/cli/capwatch experiment --config data/experiments/sensitivity.ini --threads 2 "
             "--force --out results/sensitivity\n/usr/bin/python3 plots/sensitivity.py results/sensitivity "
             "--figures docs/figures --markdown docs/results/sensitivity.md\n```\n")
    if "sweep_s" in run:
        L.append(f"revision: {revision}; wall time of the run: {float(run['sweep_s']):.0f} s "
                 f"(`sweep_s`, threads {run.get('threads', '?')}, shard {run.get('shard', '?')}, host "
                 f"{run.get('host', '?')})\n")
    else:  # a merge of shards: each shard's run.txt has its own time
        L.append(f"revision: {revision}; wall time: not recorded in this folder (a merge of shards; "
                 "each shard's run.txt has its own)\n")
    L.append(f"Full factorial: {len(cells)} link-6 models × {len(periods)} periods × {len(kappas)} κ "
             f"limits × {len(biases)} shared biases × {len(safeties)} safety distances S; "
             f"{trajectories} trajectories of {duration} s per (model, period, bias), the same seeds "
             "in every set (the same motions sampled at each period, as far as the generator's "
             f"waypoints do not depend on it); watchdogs {word_list(backends)} × criteria "
             f"{word_list(criteria)}, skip polic{'y' if len(policies) == 1 else 'ies'} "
             f"{word_list(policies)}, t_r = {num(response):g} s. " +
             "; ".join(MODEL_TEXT.get(c, f"`{c}`: a cell file of that name") for c in cells) + ".\n")

    L.append("## Streaks above the κ limit (the paper: bad conditioning only within one timestamp)\n")
    L.append("SI units. *moving*: streaks of pairs of two links of non-zero length; *one cycle*: those "
             "that last one cycle; *lengths*: the moving streaks by length in cycles; *degenerate*: "
             "streaks of pairs with the zero-length link 6 (A is singular in every cycle: each lasts "
             "the whole trajectory). *paper skips*: pairs the paper watchdog skipped per cycle, over "
             f"all its cycles (S = 0, criterion paper, skip policy `{skip_policy}`); *longest skip*: its longest skip streak in "
             "cycles. *verdict*: holds = every streak lasts one cycle; "
             "moving pairs only = every moving streak does, the degenerate ones do not; fails = some "
             "moving streak lasts longer.\n")
    L.append("| link 6 | ΔT (ms) | κ limit | bias | moving | one cycle | lengths 1 / 2–9 / 10–99 / ≥100 | "
             "longest | degenerate | paper skips | longest skip | verdict |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for cell in cells:
        for period in periods:
            for k in kappas:
                for b in biases:
                    g = groups[(cell, period, k, b)]
                    moving = g["moving"]
                    ones = sum(1 for n in moving if n == 1)
                    s = skips[(cell, period, k, b)]
                    share = s[0] / (s[2] * 1.0) if s[2] else float("nan")
                    bins = [sum(1 for n in moving if lo <= n <= hi)
                            for lo, hi in ((1, 1), (2, 9), (10, 99), (100, math.inf))]
                    L.append(f"| {model(cell)} | {ms(period)} | {kap(k)} | {num(b):g} | {len(moving)} | "
                             f"{ones} | {' / '.join(map(str, bins))} | "
                             f"{max(moving) if moving else 0} | {g['degenerate']} | "
                             f"{share:.3g} per cycle | {s[3]} | {one_timestamp_verdict(g)} |")
    L.append("")

    L.append("## Watchdog outcomes under both ground-truth models\n")
    L.append("Per trajectory, its first contact (if any) against the watchdog's first stop. *t_r rule*: "
             "in time = the first stop at least t_r before the contact; *braking*: after the stop the "
             "robots move on for t_r, then brake every joint at 4 × its velocity limit (rad/s²) to "
             "rest, in time = at rest without contact "
             "([docs/watchdog.md](../watchdog.md#outcomes)). *missed*: no stop before the contact; "
             "*late*: a stop, but not in time; unavoidable contacts (sooner than t_r after the "
             "start) apart. *false*: a first stop with no contact within 2 t_r. Lead time: contact − "
             "first stop of the avoidable contacts with a stop. κ limit matters only to `paper`.\n")
    # One row per watchdog setting; the skip policy gets a column when the run has more than one.
    many_policies = len(policies) > 1
    L.append("| link 6 | bias | S (m) | ΔT (ms) | κ limit | backend | criterion | " +
             ("skip policy | " if many_policies else "") + "contacts | unavoid. | "
             "in time / late / missed (t_r rule) | in time / late / missed (braking) | false | "
             "lead p10 / p50 / min (s) |")
    L.append("|---|---|---|---|---|---|---|" + ("---|" if many_policies else "") +
             "---|---|---|---|---|---|")
    index = collections.defaultdict(list)
    for r in watchdog:
        index[(r["cell"], r["shared_bias"], r["safety_m"], r["period_s"], r["kappa_max"], r["backend"],
               r["criterion"], r["skip_policy"])].append(r)
    for key in sorted(index, key=lambda k: (k[0], num(k[1]), num(k[2]), num(k[3]), num(k[4]), k[5], k[6],
                                            k[7])):
        rows = index[key]
        o = outcome_counts(rows, "outcome")
        bo = outcome_counts(rows, "braking_outcome")
        contacts = len(rows) - o["no_contact"]
        leads = [num(r["lead_time_s"]) for r in rows if r["outcome"] in ("in_time", "late")]
        false = sum(1 for r in rows if r["false_stop"] == "1")
        cell, b, s, p, k, be, cr, policy = key
        L.append(f"| {model(cell)} | {num(b):g} | {num(s):g} | {ms(p)} | {kap(k)} | {be} | {cr} | " +
                 (f"{policy} | " if many_policies else "") +
                 f"{contacts} | {o['unavoidable']} | {o['in_time']} / {o['late']} / {o['missed']} | "
                 f"{bo['in_time']} / {bo['late']} / {bo['missed']} | {false} | "
                 f"{fmt(percentile(leads, 0.1))} / {fmt(percentile(leads, 0.5))} / "
                 f"{fmt(min(leads) if leads else float('nan'))} |")
    L.append("")
    with open(out_path, "w") as f:
        f.write("\n".join(L) + "\n")
    return groups, index, skip_policy


def figure6(kappa_rows, out_path):
    cells = sorted({r["cell"] for r in kappa_rows})
    fig, axes = plt.subplots(1, max(1, len(cells)), figsize=(6 * max(1, len(cells)), 4), sharey=True,
                             squeeze=False)
    for ax, cell in zip(axes[0], cells):
        series = collections.defaultdict(lambda: ([], []))
        singular = set()
        for r in kappa_rows:
            if r["cell"] != cell:
                continue
            k = num(r["kappa_si"])
            if math.isinf(k):
                singular.add(r["pair"])
                continue
            series[r["pair"]][0].append(num(r["t_s"]))
            series[r["pair"]][1].append(k)
        for pair, (t, k) in sorted(series.items()):
            if pair in singular:
                continue
            ax.plot(t, k, lw=0.6)
        ax.set_yscale("log")
        ax.set_xlabel("t (s)")
        ax.set_title(f"link 6: {model(cell)} — {len(series) - len(singular & set(series))} moving pairs"
                     f"; {len(singular)} singular in some cycle (not drawn)", fontsize=9)
        for limit in (1e2, 1e3, 1e4, 1e5, 1e6):
            ax.axhline(limit, color="grey", lw=0.4, ls="--")
    axes[0][0].set_ylabel("κ∞ (SI units)")
    fig.suptitle("Figure 6 under each link-6 model (trajectory 0, ΔT = first period of the suite)")
    fig.tight_layout()
    fig.savefig(out_path, dpi=120)
    plt.close(fig)


def heat_map(groups, index, watchdog, out_path, skip_policy):
    cells = axis_values(watchdog, "cell")
    periods = axis_values(watchdog, "period_s")
    kappas = axis_values(watchdog, "kappa_max")
    biases = axis_values(watchdog, "shared_bias")
    safeties = axis_values(watchdog, "safety_m")
    cols = [(p, k) for p in periods for k in kappas]
    col_labels = [f"{ms(p)} ms\n{kap(k)}" for p, k in cols]
    fig, axes = plt.subplots(3, 1, figsize=(14, 11))
    # 1: one timestamp. 0 fails, 1 moving pairs only, 2 holds.
    rows1 = [(c, b) for c in cells for b in biases]
    m1 = np.array([[{"fails": 0, "moving pairs only": 1, "holds": 2}[one_timestamp_verdict(
        groups[(c, p, k, b)])] for p, k in cols] for c, b in rows1])
    cmap3 = ListedColormap(["#d7301f", "#fdcc8a", "#31a354"])
    axes[0].imshow(m1, cmap=cmap3, vmin=0, vmax=2, aspect="auto")
    for i, (c, b) in enumerate(rows1):
        for j, (p, k) in enumerate(cols):
            g = groups[(c, p, k, b)]
            longest = max(g["moving"]) if g["moving"] else 0
            axes[0].text(j, i, str(longest), ha="center", va="center", fontsize=7)
    axes[0].set_yticks(range(len(rows1)), [f"{model(c)}, bias {num(b):g}" for c, b in rows1])
    axes[0].set_title("'bad conditioning only within one timestamp' — green holds, amber moving pairs "
                      "only (degenerate link 6 streaks), red fails; number: longest moving streak "
                      "(cycles)", fontsize=9)
    # 2 and 3: the paper's watchdog stops every avoidable contact in time (t_r rule, braking).
    rows2 = [(c, b, s) for c in cells for b in biases for s in safeties]
    for ax, column, name in ((axes[1], "outcome", "t_r rule"), (axes[2], "braking_outcome", "braking model")):
        m = np.zeros((len(rows2), len(cols)))
        for i, (c, b, s) in enumerate(rows2):
            for j, (p, k) in enumerate(cols):
                rows = index[(c, b, s, p, k) + PAPER_WATCHDOG + (skip_policy,)]
                bad = sum(1 for r in rows if r[column] in ("late", "missed"))
                m[i, j] = 1 if bad == 0 else 0
                ax.text(j, i, str(bad), ha="center", va="center", fontsize=7)
        ax.imshow(m, cmap=ListedColormap(["#d7301f", "#31a354"]), vmin=0, vmax=1, aspect="auto")
        ax.set_yticks(range(len(rows2)), [f"{model(c)}, bias {num(b):g}, S {num(s):g}" for c, b, s in rows2])
        ax.set_title(f"paper watchdog (paper solver, paper criterion) stops every avoidable contact in "
                     f"time — {name}; number: late + missed runs", fontsize=9)
    for ax in axes:
        ax.set_xticks(range(len(cols)), col_labels, fontsize=7)
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    plt.close(fig)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results")
    ap.add_argument("--figures", default=None)
    ap.add_argument("--markdown", default=None)
    a = ap.parse_args(argv)
    for f in ("streaks.csv", "watchdog.csv", "kappa_trajectory.csv", "config.ini", "run.txt"):
        if not os.path.exists(os.path.join(a.results, f)):
            print(f"sensitivity.py: {a.results}: no {f} (not a results folder of capwatch experiment)",
                  file=sys.stderr)
            return 2
    streaks = read_rows(os.path.join(a.results, "streaks.csv"))
    watchdog = read_rows(os.path.join(a.results, "watchdog.csv"))
    if not watchdog or "braking_outcome" not in watchdog[0]:
        print(f"sensitivity.py: {a.results}/watchdog.csv: no watchdog rows with the axis columns",
              file=sys.stderr)
        return 2
    revision, run, parser = read_provenance(a.results)
    md = a.markdown or os.path.join(a.results, "..", "sensitivity.md")
    groups, index, skip_policy = markdown(a.results, md, streaks, watchdog, revision, run, parser)
    figures = a.figures or os.path.join(a.results, "..", "figures")
    os.makedirs(figures, exist_ok=True)
    figure6(read_rows(os.path.join(a.results, "kappa_trajectory.csv")),
            os.path.join(figures, "kappa_time_models.png"))
    heat_map(groups, index, watchdog, os.path.join(figures, "sensitivity_verdicts.png"), skip_policy)
    print(f"wrote {md}, {figures}/kappa_time_models.png, {figures}/sensitivity_verdicts.png")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
