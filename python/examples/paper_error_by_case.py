"""10^6 capsule pairs from numpy: the paper solver's error against the reference oracle, by the
paper's case (1..9), as a figure (docs/figures/python_paper_error_by_case.png) and a table on
standard output.

    .venv/bin/python python/examples/paper_error_by_case.py [--pairs N] [--out FIGURE]

The pairs are seeded: 80 % uniform segments in a 1 m cube, 10 % nearly parallel (angles from
1e-9 to 1e-2 rad, the paper solver's ill-conditioned side), 10 % short segments (1e-6..1e-2 m).
"""

import argparse
from pathlib import Path

import numpy as np

import capwatch

ROOT = Path(__file__).resolve().parents[2]


def make_pairs(n, seed=2024):
    rng = np.random.default_rng(seed)
    p0a, p0b = rng.uniform(-0.5, 0.5, (n, 3)), rng.uniform(-0.5, 0.5, (n, 3))
    da, db = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    da /= np.linalg.norm(da, axis=1, keepdims=True)
    db /= np.linalg.norm(db, axis=1, keepdims=True)
    la, lb = rng.uniform(0.05, 0.6, (n, 1)), rng.uniform(0.05, 0.6, (n, 1))
    kind = rng.choice(3, size=n, p=[0.8, 0.1, 0.1])
    # Nearly parallel: b's direction is a's turned by a small angle about a random normal.
    near = kind == 1
    normal = np.cross(da[near], rng.normal(size=(near.sum(), 3)))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    angle = 10 ** rng.uniform(-9, -2, (near.sum(), 1))
    db[near] = np.cos(angle) * da[near] + np.sin(angle) * normal
    short = kind == 2
    la[short] = 10 ** rng.uniform(-6, -2, (short.sum(), 1))
    radius = rng.uniform(0.0, 0.05, (n, 2))
    a = np.hstack([p0a, p0a + la * da, radius[:, :1]])
    b = np.hstack([p0b, p0b + lb * db, radius[:, 1:]])
    return a, b


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--pairs", type=int, default=1_000_000)
    p.add_argument("--out", default=str(ROOT / "docs/figures/python_paper_error_by_case.png"))
    args = p.parse_args()

    a, b = make_pairs(args.pairs)
    paper = capwatch.Backend("paper").distance_batch(a, b)
    reference = capwatch.Backend("reference").distance_batch(a, b)
    ok = paper.status == int(capwatch.Status.ok)
    error = np.abs(paper.distance - reference.distance)

    print("| case | pairs | answered (ok) | median error, m | 99th percentile, m | max, m |")
    print("|---|---|---|---|---|---|")
    cases, errors = [], []
    for case in range(1, 10):
        in_case = paper.case_id == case
        e = error[in_case & ok]
        if in_case.sum() == 0:
            continue
        cases.append(case)
        errors.append(np.maximum(e, 1e-18))
        q = np.quantile(e, [0.5, 0.99]) if len(e) else [np.nan, np.nan]
        print("| %d | %d | %d | %.3g | %.3g | %.3g |" % (case, in_case.sum(), len(e), q[0], q[1],
                                                        e.max() if len(e) else np.nan))
    for status in capwatch.Status.__members__.values():
        if status != capwatch.Status.ok:
            print("status %s: %d pairs" % (status.name, (paper.status == int(status)).sum()))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.boxplot(errors, labels=[str(c) for c in cases], whis=(1, 99), showfliers=False)
    ax.set_yscale("log")
    ax.set_xlabel("paper case")
    ax.set_ylabel("|paper - reference| distance, m (floor 1e-18)")
    ax.set_title("paper backend error by case, %s seeded pairs (whiskers 1st-99th percentile)"
                 % format(args.pairs, ","), fontsize=10)
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print("wrote", args.out)


if __name__ == "__main__":
    main()
