#!/usr/bin/env python3
"""Plots.MakeFiguresWritesNonEmptyPngs: runs a tiny experiment with every sweep, then
plots/make_figures.py on its folder, and checks that each of the six figures is a non-empty PNG.
Exit 77 (CTest SKIP_RETURN_CODE) when matplotlib or numpy is not installed.

usage: test_make_figures.py CAPWATCH_BINARY SOURCE_DIR
"""
import os
import subprocess
import sys
import tempfile

FIGURES = ["latency.png", "error_cdf.png", "kappa_time.png", "streaks.png", "lead_time.png",
           "case_regions.png"]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def main(capwatch, source):
    try:
        import matplotlib  # noqa: F401
        import numpy  # noqa: F401
    except ImportError as e:
        print(f"skipped: {e}")
        return 77
    with tempfile.TemporaryDirectory() as tmp:
        config = os.path.join(tmp, "tiny.ini")
        with open(config, "w") as f:
            f.write(f"""[experiment]
name = plots
backends = paper,exact
[cell]
file = {source}/data/cells/two_irb120.ini
never_close_samples = 20
[pairs]
sets = random,near_parallel
count = 20
[configurations]
count = 5
[trajectories]
count = 2
duration_s = 0.4
[watchdog]
ground_truth_substeps = 1
criteria = paper
[latency]
pairs = 20
cycles = 20
warmup = 2
""")
        results = os.path.join(tmp, "results")
        subprocess.run([capwatch, "experiment", "--config", config, "--out", results], check=True)
        figures = os.path.join(tmp, "figures")
        subprocess.run([sys.executable, os.path.join(source, "plots", "make_figures.py"), results,
                        "--out", figures], check=True)
        for name in FIGURES:
            path = os.path.join(figures, name)
            if not os.path.exists(path):
                print(f"missing {name}")
                return 1
            with open(path, "rb") as png:
                head = png.read(8)
            if head != PNG_SIGNATURE or os.path.getsize(path) < 1000:
                print(f"{name} is not a non-empty PNG ({os.path.getsize(path)} bytes)")
                return 1
    print("ok: five non-empty PNGs")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
