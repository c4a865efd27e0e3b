"""python3 -m capwatch.sweep: an experiment sweep on a Dask cluster (capwatch.dask).

    python3 -m capwatch.sweep --scheduler tcp://HOST:8786 --config data/experiments/paper.ini \\
        --shards 16 --out results/paper

--local-workers N starts a LocalCluster of N single-threaded worker processes instead of
connecting to a scheduler. --set section.key=value overrides a config key (repeatable).
"""

from __future__ import annotations

import argparse
import sys
from typing import List, Optional

import capwatch
import capwatch.dask


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python3 -m capwatch.sweep",
        allow_abbrev=False,  # flags spelt in full, as in every parser of capwatch's CLI
        description="Runs `capwatch experiment --config FILE` as SHARDS Dask tasks (the runner's "
        "--shard i/N) and merges them into OUT, which equals a single run byte for byte except "
        "the timings (latency.csv, timing.*, run.txt) and fcl-gjk's answers (they differ in their "
        "last digits between any two runs).",
    )
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--scheduler", help="address of a Dask scheduler, e.g. tcp://host:8786")
    where.add_argument("--local-workers", type=int, metavar="N",
                       help="start a LocalCluster of N worker processes (one thread each)")
    p.add_argument("--config", required=True, help="experiment config (INI)")
    p.add_argument("--shards", type=int, required=True, help="number of shards (tasks)")
    p.add_argument("--out", required=True, help="merged results folder")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a config key (as --section.key of capwatch experiment)")
    p.add_argument("--threads", type=int, help="runner threads per task (default 1)")
    p.add_argument("--backend", help="experiment.backends = BACKEND")
    p.add_argument("--keep-shards", action="store_true", help="keep the shard folders")
    p.add_argument("--force", action="store_true",
                   help="write an output estimated above 1 GiB (as capwatch experiment --force)")
    return p


def main(argv: Optional[List[str]] = None) -> int:
    args = _parser().parse_args(argv)
    overrides = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep or not key:
            print("capwatch.sweep: --set: expected SECTION.KEY=VALUE, got %r" % item,
                  file=sys.stderr)
            return 2
        if key in overrides:
            # As the CLI refuses a flag given twice: the second value would silently win.
            print("capwatch.sweep: --set: %s is given twice (%r and %r)" % (key, overrides[key], value),
                  file=sys.stderr)
            return 2
        overrides[key] = value
    if args.local_workers is not None and args.local_workers < 1:
        # A LocalCluster without workers would take the tasks and never run them.
        print("capwatch.sweep: --local-workers: must be at least 1, got %d" % args.local_workers,
              file=sys.stderr)
        return 2
    from distributed import Client, LocalCluster

    cluster = None
    try:
        if args.local_workers is not None:
            cluster = LocalCluster(n_workers=args.local_workers, threads_per_worker=1,
                                   processes=True, dashboard_address=None)
            client = Client(cluster)
        else:
            try:
                client = Client(args.scheduler)
            except ValueError as e:
                # An address Dask cannot read ("missing port number"): bad input, one line.
                print("capwatch.sweep: --scheduler: %s" % e, file=sys.stderr)
                return 2
        with client:
            capwatch.dask.run_experiment(
                args.config, client, args.shards, args.out, overrides=overrides,
                threads=args.threads, backend=args.backend, keep_shards=args.keep_shards,
                force=args.force,
            )
    except capwatch.InputError as e:
        print("capwatch.sweep: %s" % e, file=sys.stderr)
        return 2
    except OSError as e:
        # No scheduler at the address, or an output that cannot be written: one line, exit 1 (the
        # CLI's exit for an output error).
        print("capwatch.sweep: %s" % e, file=sys.stderr)
        return 1
    finally:
        if cluster is not None:
            cluster.close()
    print("wrote %s" % args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
