"""capwatch from Python: capsule distance backends, robot cells, the collision watchdog and the
experiment runner of the capwatch C++ library, on numpy arrays.

Every function calls the library (and the option handling of the ``capwatch`` command line), so
results, defaults and error messages are the CLI's. See docs/python.md.

    >>> import capwatch
    >>> b = capwatch.Backend("exact")
    >>> b.distance([0, 0, 0, 1, 0, 0, 0.1], [0.5, -0.5, 1, 0.5, 0.5, 1, 0.2]).distance
    0.7
"""

from __future__ import annotations

import json
import operator
import os
from typing import TYPE_CHECKING, Any, Mapping, NamedTuple, Optional, Sequence, Tuple, Union

from capwatch._capwatch import (  # noqa: F401  (re-exported)
    Backend,
    BatchResult,
    Cell,
    CellWatchdog,
    DistanceResult,
    InputError,
    OutputError,
    Status,
    __version__,
    backends,
    build_info,
    merge,
    simd_target,
    simd_targets,
)
from capwatch import _capwatch

__all__ = [
    "Backend",
    "BatchResult",
    "Cell",
    "CellWatchdog",
    "DistanceResult",
    "InputError",
    "OutputError",
    "ReplayResult",
    "Status",
    "backends",
    "build_info",
    "merge",
    "replay",
    "run_experiment",
    "experiment_args",
    "simd_target",
    "simd_targets",
]

if TYPE_CHECKING:
    import numpy as np

# numpy is imported where it is used: `import capwatch` itself stays cheap.
PathLike = Union[str, "os.PathLike[str]"]


class ReplayResult(NamedTuple):
    """What :func:`replay` returns: ``cycles`` (a structured array, one record per cycle after
    the priming sample) and ``summary`` (the dict ``capwatch replay`` prints as JSON)."""

    cycles: "np.ndarray"
    summary: dict


def _text_column(values: Sequence[str]) -> "np.ndarray":
    import numpy as np

    return np.array(values, dtype=str) if len(values) else np.array([], dtype="U1")


def replay(
    cell: Union[Cell, PathLike],
    trajectory: Union[PathLike, np.ndarray],
    *,
    backend: Optional[str] = None,
    criterion: Optional[str] = None,
    skip_policy: Optional[str] = None,
    response_time: Optional[float] = None,
    safety: Optional[float] = None,
    kappa_max: Optional[float] = None,
    bound_speeds: Optional[str] = None,
    guard: Optional[str] = None,
    guard_timeout: Optional[float] = None,
    substeps: Optional[int] = None,
) -> ReplayResult:
    """Replays a trajectory through the cell watchdog, as ``capwatch replay`` does.

    ``cell`` is a :class:`Cell` or a cell file; ``trajectory`` a trajectory CSV or a float64
    array of shape (T, 1 + num_joints) whose column 0 is the time (s) and the rest the cell joint
    vector (rad). Keyword arguments are the flags of ``capwatch replay`` (``skip_policy`` is
    ``--skip-policy``); None keeps the CLI's default. Returns :class:`ReplayResult`: ``cycles``
    with fields t, verdict ('go'/'stop'), stop, margin, distance, pair, pair_index, skipped,
    escalated, condition_max, reason, detail; ``summary`` with the CLI's summary keys.
    """
    if not isinstance(cell, Cell):
        cell = Cell.load(os.fspath(cell))
    raw = _capwatch._replay(
        cell,
        trajectory,
        backend=backend,
        criterion=criterion,
        skip_policy=skip_policy,
        response_time=response_time,
        safety=safety,
        kappa_max=kappa_max,
        bound_speeds=bound_speeds,
        guard=guard,
        guard_timeout=guard_timeout,
        substeps=substeps,
    )
    import numpy as np

    c = raw["cycles"]
    columns = {
        "t": c["t"],
        "verdict": np.where(c["stop"], "stop", "go").astype("U4"),
        "stop": c["stop"],
        "margin": c["margin"],
        "distance": c["distance"],
        "pair": _text_column(c["pair"]),
        "pair_index": c["pair_index"],
        "skipped": c["skipped"],
        "escalated": c["escalated"],
        "condition_max": c["condition_max"],
        "reason": _text_column(c["reason"]),
        "detail": _text_column(c["detail"]),
    }
    dtype = np.dtype([(name, col.dtype) for name, col in columns.items()])
    cycles = np.empty(len(c["t"]), dtype=dtype)
    for name, col in columns.items():
        cycles[name] = col
    return ReplayResult(cycles, json.loads(raw["summary_json"]))


def _flag_value(value: Any) -> str:
    if isinstance(value, bool):
        # The config's yes/no keys (trajectories.checked) read true/false; a number key refuses
        # them, where 1/0 would have made pairs.count=True a count of 1.
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return ",".join(_flag_value(v) for v in value)
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _integer(value: Any, name: str) -> int:
    """value as an int, refusing what Python would convert silently (a bool, a float)."""
    numpy_bool = type(value).__name__ in ("bool_", "bool") and hasattr(value, "dtype")
    if isinstance(value, bool) or numpy_bool:
        raise TypeError("%s: expected an integer, got %r" % (name, value))
    try:
        return operator.index(value)
    except TypeError:
        raise TypeError("%s: expected an integer, got %r" % (name, value)) from None


def experiment_args(
    config: PathLike,
    overrides: Optional[Mapping[str, Any]] = None,
    out: Optional[PathLike] = None,
    *,
    threads: Optional[int] = None,
    shard: Union[None, str, Tuple[int, int]] = None,
    backend: Optional[str] = None,
    force: bool = False,
) -> list:
    """The ``capwatch experiment`` arguments that :func:`run_experiment` runs: ``--config``, one
    ``--section.key VALUE`` per override (lists are joined with commas, booleans are true/false as the
    config's yes/no keys read them), ``--out``, ``--threads``, ``--shard i/N``, ``--backend``,
    ``--force``."""
    args = ["--config", os.fspath(config)]
    for key, value in (overrides or {}).items():
        args += ["--" + key, _flag_value(value)]
    if out is not None:
        args += ["--out", os.fspath(out)]
    if threads is not None:
        args += ["--threads", str(_integer(threads, "threads"))]
    if shard is not None:
        if isinstance(shard, str):
            args += ["--shard", shard]
        else:
            parts = tuple(shard)
            if len(parts) != 2:
                raise TypeError("shard: expected (i, N) or 'i/N', got %r" % (shard,))
            args += ["--shard", "%d/%d" % tuple(_integer(p, "shard") for p in parts)]
    if backend is not None:
        args += ["--backend", backend]
    if force:
        args.append("--force")
    return args


def run_experiment(
    config: PathLike,
    overrides: Optional[Mapping[str, Any]] = None,
    out: Optional[PathLike] = None,
    *,
    threads: Optional[int] = None,
    shard: Union[None, str, Tuple[int, int]] = None,
    backend: Optional[str] = None,
    force: bool = False,
    progress: bool = False,
) -> dict:
    """Runs ``capwatch experiment --config CONFIG`` in this process and returns its summary.json
    as a dict.

    ``overrides`` maps config keys to values (``{"pairs.count": 100}`` is ``--pairs.count 100``);
    ``out`` is the results folder (default: the config's output.dir); ``shard`` ("i/N" or
    ``(i, N)``) runs one of the runner's deterministic shards (merge them with :func:`merge`);
    ``progress`` prints the runner's progress lines on stderr. The GIL is released while it runs.
    Bad input raises :class:`InputError` with the CLI's message.
    """
    args = experiment_args(
        config, overrides, out, threads=threads, shard=shard, backend=backend, force=force
    )
    out_dir = _capwatch._run_experiment(args, progress)
    with open(os.path.join(out_dir, "summary.json"), encoding="utf-8") as f:
        return json.load(f)
