#!/usr/bin/env python3
"""Plots.SensitivityTablesAndFigures: runs a tiny grid of axes (two link-6 models x two periods x
two kappa limits x two safety distances, one trajectory each, two skip policies) through `capwatch
experiment`, then plots/sensitivity.py on it, and checks the markdown's tables cover every
combination (a streak row per model x period x kappa x bias, a watchdog row per model x bias x S x
period x kappa x backend x criterion x skip policy, the policy in a column of its own, so that
rows of two policies are never pooled), that a limit which is no power of ten is printed as it is
(300000, not rounded to 1e5), that the header names the run's policies, and that both figures are
non-empty PNGs. Exit 77 (CTest SKIP_RETURN_CODE) when
matplotlib or numpy is not installed.

usage: test_sensitivity.py CAPWATCH_BINARY SOURCE_DIR
"""
import os
import subprocess
import sys
import tempfile

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def main(capwatch, source):
    try:
        import matplotlib  # noqa: F401
        import numpy  # noqa: F401
    except ImportError as e:
        print(f"skipped: {e}")
        return 77
    with tempfile.TemporaryDirectory() as tmp:
        config = os.path.join(tmp, "grid.ini")
        with open(config, "w") as f:
            f.write(f"""[experiment]
name = grid
backends = paper,exact
kappa_max = 1e2,3e5
[cell]
file = {source}/data/cells/two_irb120.ini,{source}/data/cells/two_irb120_tool.ini
never_close_samples = 0
[pairs]
sets =
count = 0
[trajectories]
count = 1
duration_s = 0.3
period_s = 0.004,0.05
[watchdog]
criteria = paper
skip_policies = previous,stop
safety_m = 0,0.05
ground_truth_substeps = 1
[metrics]
names = conditioning,watchdog
""")
        results = os.path.join(tmp, "results")
        subprocess.run([capwatch, "experiment", "--config", config, "--out", results], check=True)
        figures = os.path.join(tmp, "figures")
        md = os.path.join(tmp, "sensitivity.md")
        subprocess.run([sys.executable, os.path.join(source, "plots", "sensitivity.py"), results,
                        "--figures", figures, "--markdown", md], check=True)
        with open(md) as f:
            lines = f.read().splitlines()
        streak_rows = [l for l in lines if l.startswith("| flange point |") or l.startswith("| tool segment |")]
        watchdog_rows = [l for l in streak_rows if l.count("|") > 13]
        streak_rows = [l for l in streak_rows if l.count("|") <= 13]
        if len(streak_rows) != 2 * 2 * 2 * 1 or len(watchdog_rows) != 2 * 1 * 2 * 2 * 2 * 2 * 1 * 2:
            print(f"expected 8 streak rows and 64 watchdog rows, got {len(streak_rows)} and "
                  f"{len(watchdog_rows)}")
            return 1
        for policy in ("previous", "stop"):
            if sum(1 for l in watchdog_rows if f"| {policy} |" in l) != 32:
                print(f"expected 32 watchdog rows of skip policy {policy}")
                return 1
        if not any("| 300000 |" in l for l in streak_rows):
            print("the limit 3e5 is not printed as 300000")
            return 1
        if not any("skip policies `previous` and `stop`" in l for l in lines):
            print("the header does not name the run's skip policies")
            return 1
        if not any(l.endswith("| moving pairs only |") or l.endswith("| fails |") for l in streak_rows
                   if l.startswith("| flange point |")):
            print("the flange-point model's degenerate link-6 streaks are missing")
            return 1
        # The same grid as two shards, merged: the same rows, and a header that says the wall
        # time is not recorded in a merged folder (it said "nan s").
        shards = []
        for i in (0, 1):
            shards.append(os.path.join(tmp, f"s{i}"))
            subprocess.run([capwatch, "experiment", "--config", config, "--out", shards[-1],
                            "--shard", f"{i}/2"], check=True, stdout=subprocess.DEVNULL)
        merged = os.path.join(tmp, "merged")
        subprocess.run([capwatch, "merge", *shards, "--out", merged], check=True,
                       stdout=subprocess.DEVNULL)
        md2 = os.path.join(tmp, "merged.md")
        subprocess.run([sys.executable, os.path.join(source, "plots", "sensitivity.py"), merged,
                        "--figures", os.path.join(tmp, "figures2"), "--markdown", md2], check=True)
        with open(md2) as f:
            merged_lines = f.read().splitlines()
        if not any("wall time: not recorded in this folder (a merge of shards" in l for l in merged_lines):
            print("the merged folder's header does not say that its wall time is not recorded")
            return 1
        if [l for l in merged_lines if l.startswith("| ")] != [l for l in lines if l.startswith("| ")]:
            print("the merged folder's tables differ from the single run's")
            return 1
        for name in ("kappa_time_models.png", "sensitivity_verdicts.png"):
            path = os.path.join(figures, name)
            with open(path, "rb") as png:
                head = png.read(8)
            if head != PNG_SIGNATURE or os.path.getsize(path) < 1000:
                print(f"{name} is not a non-empty PNG")
                return 1
    print("ok: tables over every combination, two non-empty PNGs")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
