#!/usr/bin/env python3
"""Experiment.AnInterruptedRunLeavesNothingBehind: starts a long `capwatch experiment`, waits until
its temporary folder exists (the run is under way), sends SIGINT (then, in a second run, SIGTERM)
and checks what an interrupted run promises: one stderr line naming the signal, then death by that
signal (a shell's 130, 143: a loop over shards stops), and no output folder, no `<out>.tmp-<pid>`
and no `<out>.capwatch-lock` left behind. Before, the default action killed the process and left
both.

usage: test_interrupt.py CAPWATCH_BINARY SOURCE_DIR
"""
import glob
import os
import signal
import subprocess
import sys
import tempfile
import time


def run_and_interrupt(capwatch, source, tmp, sig):
    config = os.path.join(tmp, "long.ini")
    with open(config, "w") as f:
        f.write(f"""[experiment]
name = long
backends = exact
[cell]
file = {source}/data/cells/two_irb120.ini
[pairs]
count = 0
[configurations]
count = 0
[grid]
joints =
[trajectories]
count = 5000
duration_s = 10
[watchdog]
criteria = paper
[metrics]
names = watchdog
""")
    out = os.path.join(tmp, f"out_{sig.name}")
    p = subprocess.Popen([capwatch, "experiment", "--config", config, "--out", out, "--threads", "1",
                          "--force"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not glob.glob(out + ".tmp-*") and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    if p.poll() is not None:
        print(f"the run ended before it could be interrupted: rc {p.returncode}: {p.stderr.read()}")
        return False
    time.sleep(0.3)  # well inside the sweeps
    p.send_signal(sig)
    try:
        _, err = p.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        p.kill()
        print(f"{sig.name}: the run did not stop within 60 s")
        return False
    ok = True
    # Death by the signal itself (a shell reports 128 + its number), so that a shell loop over
    # shards stops too.
    if p.returncode != -sig.value:
        print(f"{sig.name}: returncode {p.returncode}, expected {-sig.value} (killed by it); stderr: {err}")
        ok = False
    lines = [l for l in err.splitlines() if "interrupted" in l]
    expected = f"capwatch experiment: interrupted by {sig.name}; nothing written, {out} is as it was"
    if lines != [expected]:
        print(f"{sig.name}: stderr {err!r}, expected the one line {expected!r}")
        ok = False
    left = [p for p in (glob.glob(out + "*")) if os.path.exists(p)]
    if left:
        print(f"{sig.name}: left behind: {left}")
        ok = False
    return ok


def main(capwatch, source):
    with tempfile.TemporaryDirectory() as tmp:
        ok = all([run_and_interrupt(capwatch, source, tmp, s) for s in (signal.SIGINT, signal.SIGTERM)])
    print("ok" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
