"""Shared fixtures of the capwatch Python tests: the checkout, the capwatch CLI of the same build
(CAPWATCH_CLI, else build/cli/capwatch), and a run of it."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def cli() -> str:
    path = os.environ.get("CAPWATCH_CLI", str(ROOT / "build" / "cli" / "capwatch"))
    if not os.access(path, os.X_OK):
        pytest.fail("the capwatch CLI is needed for the comparisons: set CAPWATCH_CLI (%s)" % path)
    return path


@pytest.fixture(scope="session")
def run_cli(cli):
    def run(*args, check=True):
        r = subprocess.run([cli, *map(str, args)], capture_output=True, text=True, cwd=ROOT)
        if check and r.returncode != 0:
            raise AssertionError("capwatch %s: exit %d: %s" % (" ".join(map(str, args)),
                                                              r.returncode, r.stderr))
        return r

    return run


# A small experiment of every sweep on the two-IRB 120 cell (seconds): the one the C++ tests use.
TINY_CONFIG = """[experiment]
name = tiny
seed = 5
backends = paper,exact
[cell]
file = {root}/data/cells/two_irb120.ini
never_close_samples = 50
[pairs]
sets = random,near_parallel,zero_length
count = 7
[configurations]
count = 5
[grid]
joints = r1.q2
steps = 3
[trajectories]
count = 3
duration_s = 0.2
figure6 = 1
[watchdog]
ground_truth_substeps = 1
criteria = paper
[latency]
pairs = 5
cycles = 5
warmup = 1
"""

# Files whose bytes depend on the run (timings), so a merge and a single run differ there; the
# manifest lists their checksums.
RUN_SPECIFIC = {"latency.csv", "timing.json", "timing.md", "run.txt", "manifest.csv"}


@pytest.fixture()
def tiny_config(tmp_path) -> Path:
    path = tmp_path / "tiny.ini"
    path.write_text(TINY_CONFIG.format(root=ROOT))
    return path


def folder_files(path: Path) -> dict:
    return {str(p.relative_to(path)): p.read_bytes()
            for p in sorted(path.rglob("*")) if p.is_file()}
