"""Experiment sweeps on a Dask cluster: the runner's deterministic shards (``--shard i/N``) run
as tasks on the workers, come back to the client as files, and are merged there (``capwatch
merge``) into one results folder that equals a single run byte for byte (timings aside, and
``fcl-gjk``'s answers, which differ in their last digits between any two runs).

Workers need capwatch importable and the experiment's input files (the config and the cell files
it names) at the same paths as the client; the results travel back through Dask, so no shared
output folder is needed. See docs/python.md.
"""

from __future__ import annotations

import os
import shutil
import signal
import sys
import tempfile
import threading
import time
from typing import Any, Callable, Dict, Mapping, Optional, Union

import capwatch

__all__ = ["run_experiment", "run_shard"]


def _read_folder(root: str) -> Dict[str, bytes]:
    files: Dict[str, bytes] = {}
    for folder, _, names in os.walk(root):
        for name in names:
            path = os.path.join(folder, name)
            with open(path, "rb") as f:
                files[os.path.relpath(path, root)] = f.read()
    return files


def _write_folder(root: str, files: Mapping[str, bytes]) -> None:
    for rel, data in files.items():
        path = os.path.join(root, rel)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "wb") as f:
            f.write(data)


def run_shard(
    config: str,
    index: int,
    count: int,
    overrides: Optional[Mapping[str, Any]] = None,
    threads: Optional[int] = None,
    backend: Optional[str] = None,
    force: bool = False,
) -> Dict[str, bytes]:
    """One task: shard ``index``/``count`` of the experiment in a temporary folder of the worker,
    returned as {relative path: bytes} (every file, manifest.csv included)."""
    tmp = tempfile.mkdtemp(prefix="capwatch-shard-")
    try:
        out = os.path.join(tmp, "shard")
        capwatch.run_experiment(
            config, overrides, out, threads=threads, shard=(index, count), backend=backend,
            force=force,
        )
        return _read_folder(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _print_progress(done: int, total: int, index: int, elapsed_s: float) -> None:
    print(
        "capwatch.dask: shard %d/%d done (%d of %d, %.1f s)"
        % (index, total, done, total, elapsed_s),
        file=sys.stderr,
        flush=True,
    )


def _exit_on_sigterm(signum, frame):
    raise SystemExit(128 + signum)


def run_experiment(
    config: Union[str, "os.PathLike[str]"],
    client: Any,
    shards: int,
    out: Union[str, "os.PathLike[str]"],
    *,
    overrides: Optional[Mapping[str, Any]] = None,
    threads: Optional[int] = None,
    backend: Optional[str] = None,
    progress: Union[bool, Callable[[int, int, int, float], None]] = True,
    keep_shards: bool = False,
    force: bool = False,
) -> dict:
    """Runs the experiment of ``config`` as ``shards`` Dask tasks on ``client``
    (a ``distributed.Client``), merges the shards into ``out`` and returns the merged summary.

    ``overrides``, ``threads`` (per task), ``backend`` and ``force`` (write an output estimated
    above 1 GiB, which each shard otherwise refuses) are those of :func:`capwatch.run_experiment`. ``progress``: True prints a line on stderr as each shard
    finishes; a callable gets ``(done, total, shard_index, elapsed_s)``. The shard folders are
    written next to ``out`` (``<out>.shards-*``) and removed after the merge unless
    ``keep_shards``. A failed shard raises its error (InputError with the CLI's message).
    """
    from distributed import as_completed

    shards = capwatch._integer(shards, "shards")  # TypeError for True, 2.5 or "2": no truncation
    config = os.path.abspath(os.fspath(config))
    # The results folder as the merge will judge it, before any work: "" (which abspath would turn
    # into the current folder), a file, someone else's folder, or a folder that holds the config.
    capwatch._capwatch._check_output_folder(os.fspath(out), [config], "out", "config")
    out = os.path.abspath(os.fspath(out))
    # Bad input (the shard count against the runner's limit shards included) fails here, once,
    # before any task is sent.
    try:
        capwatch._capwatch._check_experiment_args(
            capwatch.experiment_args(config, overrides, out, threads=threads, backend=backend,
                                     shard=(0, shards), force=force)
        )
    except capwatch.InputError as e:
        # Shard 0 of `shards` is checked as the runner's --shard 0/N: an error there is the count's.
        text = str(e)
        if text.startswith("--shard: "):
            raise capwatch.InputError("shards: " + text[len("--shard: "):]) from None
        raise
    report = _print_progress if progress is True else (progress or None)
    # The folder the shards come back to, before any task is sent: an output that cannot be
    # written fails without running the experiment.
    parent = os.path.dirname(out) or "."
    os.makedirs(parent, exist_ok=True)
    shard_root = tempfile.mkdtemp(prefix=os.path.basename(out) + ".shards-", dir=parent)
    futures = {}
    # A SIGTERM (a batch system's kill) ends the sweep through the clean-up below, exit status
    # 128 + 15, instead of leaving the shard folders behind; only the main thread can set it.
    previous_sigterm = None
    if threading.current_thread() is threading.main_thread():
        previous_sigterm = signal.signal(signal.SIGTERM, _exit_on_sigterm)
    try:
        start = time.monotonic()
        futures = {
            client.submit(
                run_shard, config, i, shards, overrides, threads, backend, force,
                key="capwatch-shard-%d-of-%d-%s" % (i, shards, os.urandom(4).hex()), pure=False,
            ): i
            for i in range(shards)
        }
        dirs = []
        for done, future in enumerate(as_completed(futures), start=1):
            index = futures[future]
            folder = os.path.join(shard_root, "shard-%d-of-%d" % (index, shards))
            _write_folder(folder, future.result())
            dirs.append(folder)
            if report:
                report(done, shards, index, time.monotonic() - start)
        capwatch.merge(sorted(dirs), out, inputs=[config])
    finally:
        for future in futures:
            future.cancel()
        if not keep_shards:
            shutil.rmtree(shard_root, ignore_errors=True)
        if previous_sigterm is not None:
            signal.signal(signal.SIGTERM, previous_sigterm)
    import json

    with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
        return json.load(f)
