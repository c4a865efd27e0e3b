"""Cells, forward kinematics, replay and the cell watchdog from Python against the CLI."""

import csv
import json
import math

import numpy as np
import pytest

import capwatch

TRAJECTORIES = ["collide_s5.csv", "safe_s6.csv"]


@pytest.fixture(scope="module")
def cell(root):
    return capwatch.Cell.load(str(root / "data/cells/two_irb120.ini"))


def test_fk_of_the_first_robot_equals_capwatch_fk(root, run_cli, cell):
    # Proves Cell.fk is the library's FK: robot r1 (base at the world origin) gives the capsules
    # that `capwatch fk` prints for its model, to the last bit.
    q = np.array([[0.3, -0.4, 0.5, 0.2, -0.7, 1.1], [0.0] * 6])
    out = json.loads(run_cli("fk", "--robot", root / "data/robots/irb120.urdf", "--capsules",
                             root / "data/robots/irb120.capsules.ini",
                             "--q", ",".join(repr(v) for v in q[0])).stdout)
    caps = cell.fk(q)
    names = cell.component_names
    assert caps.shape == (len(names), 7)
    for c in out["capsules"]:
        row = caps[names.index("r1." + c["name"])]
        assert list(row) == c["p0"] + c["p1"] + [c["radius"]], c["name"]


def test_fk_of_a_one_robot_cell_reads_a_2d_array_as_a_batch(root, tmp_path):
    # Proves that in a cell of one robot, where (robots, joints) = (1, 6) and a batch of one
    # configuration (T, num_joints) = (1, 6) have the same shape, a 2-D q is the batch: the result
    # is (1, C, 7), its one entry the FK of the 1-D configuration.
    robots = root / "data/robots"
    cell_file = tmp_path / "one.ini"
    cell_file.write_text("[robot]\nname = solo\nmodel = %s\ncapsules = %s\nbase_xyz_m = 0, 0, 0\n"
                         % (robots / "irb120.urdf", robots / "irb120.capsules.ini"))
    one = capwatch.Cell.load(str(cell_file), pairs="all")  # one robot: no inter pairs
    q = np.array([0.3, -0.4, 0.5, 0.2, -0.7, 1.1])
    single = one.fk(q)
    batch = one.fk(q.reshape(1, 6))
    assert batch.shape == (1,) + single.shape
    np.testing.assert_array_equal(batch[0], single)
    np.testing.assert_array_equal(one.fk(np.stack([q, q]))[1], single)


def test_fk_of_many_equals_fk_of_each_and_shapes_are_checked(cell):
    # Proves the batched FK equals the one-configuration FK in both input layouts, and that bad
    # joint arrays are refused by name (NaN and out-of-limit values as InputError, like the CLI).
    rng = np.random.default_rng(3)
    lo, hi = cell.lower_limits, cell.upper_limits
    q = rng.uniform(lo, hi, (4, cell.num_joints))
    many = cell.fk(q)
    assert many.shape == (4, len(cell.component_names), 7)
    for t in range(4):
        np.testing.assert_array_equal(many[t], cell.fk(q[t]))
        np.testing.assert_array_equal(many[t], cell.fk(q[t].reshape(2, 6)))
    np.testing.assert_array_equal(cell.fk(q.reshape(4, 2, 6)), many)
    bad = q[1].copy()
    bad[3] = np.nan
    with pytest.raises(capwatch.InputError, match=r"^q\[3\] \(r1\."):
        cell.fk(bad)
    with pytest.raises(capwatch.InputError, match=r"^q\[2\]\[0\]"):
        q2 = q.copy()
        q2[2, 0] = hi[0] + 1
        cell.fk(q2)
    assert np.isfinite(cell.fk(hi + 0.1, enforce_limits=False)).all()
    with pytest.raises(ValueError, match=r"^q: expected shape \(12,\)"):
        cell.fk(np.zeros(11))
    with pytest.raises(TypeError, match="^q: "):
        cell.fk(np.zeros(12, dtype=np.int64))


def test_cell_load_errors_are_the_clis(root, run_cli, tmp_path):
    # Proves a missing cell file and a bad --pairs value raise InputError with the CLI's message.
    missing = str(tmp_path / "nope.ini")
    with pytest.raises(capwatch.InputError) as e:
        capwatch.Cell.load(missing)
    r = run_cli("replay", "--cell", missing, "--trajectory", "x.csv", check=False)
    assert r.returncode == 2 and r.stderr == "capwatch replay: %s\n" % e.value
    with pytest.raises(capwatch.InputError, match="^--pairs: unknown value 'some'"):
        capwatch.Cell.load(str(root / "data/cells/two_irb120.ini"), pairs="some")


def read_cycles_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def same_number(a, text):
    b = float(text)
    return (np.isnan(a) and np.isnan(b)) or a == b


def test_cell_load_takes_path_objects_and_refuses_other_types(root):
    # Proves Cell.load takes an os.PathLike (pathlib.Path) for the cell and its candidate file as
    # replay() does (it raised a TypeError about incompatible arguments), giving the same cell as
    # the str path, and refuses a non-path with a TypeError naming the argument.
    import pathlib

    path = root / "data" / "cells" / "two_irb120.ini"
    by_str = capwatch.Cell.load(str(path))
    by_path = capwatch.Cell.load(pathlib.Path(path))
    assert by_path.component_names == by_str.component_names
    np.testing.assert_array_equal(by_path.pairs, by_str.pairs)
    with pytest.raises(TypeError, match="^path: expected a path"):
        capwatch.Cell.load(5)
    with pytest.raises(TypeError, match="^candidates: expected a path"):
        capwatch.Cell.load(str(path), candidates=3.0)
    with pytest.raises(capwatch.InputError, match="cannot open file"):
        capwatch.Cell.load(str(path), candidates=pathlib.Path("/nonexistent/c.csv"))


@pytest.mark.parametrize("trajectory", TRAJECTORIES)
@pytest.mark.parametrize("backend,criterion", [("paper", "paper"), ("exact", "bound")])
def test_replay_equals_capwatch_replay(root, run_cli, cell, tmp_path, trajectory, backend,
                                       criterion):
    # Proves capwatch.replay is `capwatch replay`: the same summary (every key) and the same
    # verdict, margin, deciding pair, counts and reason in every cycle, on the shipped trajectories.
    path = str(root / "data/trajectories" / trajectory)
    out = tmp_path / "out"
    run_cli("replay", "--cell", root / "data/cells/two_irb120.ini", "--trajectory", path,
            "--backend", backend, "--criterion", criterion, "--out", out)
    res = capwatch.replay(cell, path, backend=backend, criterion=criterion)
    assert res.summary == json.loads((out / "summary.json").read_text())
    rows = read_cycles_csv(out / "cycles.csv")
    # The largest condition number of the run is the summary's, infinite ones included (the paper
    # backend's degenerate pairs; JSON carries them as 1e999, not as null).
    reported = [float(row["condition_max"]) for row in rows
                if not math.isnan(float(row["condition_max"]))]
    assert res.summary["condition_max"] == (max(reported) if reported else None)
    assert (backend == "paper") == bool(reported)
    assert len(rows) == len(res.cycles) == res.summary["cycles"]
    for row, c in zip(rows, res.cycles):
        assert same_number(c["t"], row["t"])
        assert c["verdict"] == row["verdict"] and c["stop"] == (row["verdict"] == "stop")
        assert same_number(c["margin"], row["min_margin"])
        assert same_number(c["condition_max"], row["condition_max"])
        assert c["pair"] == row["pair"] and c["reason"] == row["reason"]
        assert c["skipped"] == int(row["skipped"]) and c["escalated"] == int(row["escalated"])
        assert c["detail"] == row["detail"]


def trajectory_array(path):
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def test_replay_of_an_array_equals_the_replay_of_its_file(root, cell):
    # Proves a numpy trajectory goes through the same reader: same cycles and summary as the file.
    path = str(root / "data/trajectories/collide_s5.csv")
    from_file = capwatch.replay(cell, path, backend="exact")
    from_array = capwatch.replay(cell, trajectory_array(path), backend="exact")
    assert from_array.cycles.dtype == from_file.cycles.dtype
    for name in from_file.cycles.dtype.names:
        np.testing.assert_array_equal(from_array.cycles[name], from_file.cycles[name], name)
    assert from_array.summary["trajectory"] == "<array>"
    assert {**from_array.summary, "trajectory": path} == from_file.summary


def test_replay_errors(root, run_cli, cell):
    # Proves bad watchdog options and bad trajectories raise the CLI's InputError (same message),
    # and a wrongly shaped array a ValueError naming the argument.
    path = str(root / "data/trajectories/safe_s6.csv")
    with pytest.raises(capwatch.InputError) as e:
        capwatch.replay(cell, path, criterion="nope")
    r = run_cli("replay", "--trajectory", path, "--criterion", "nope", check=False)
    assert r.returncode == 2 and r.stderr == "capwatch replay: %s\n" % e.value
    with pytest.raises(capwatch.InputError, match="^--response-time: "):
        capwatch.replay(cell, path, response_time=-1.0)
    with pytest.raises(capwatch.InputError, match="^--backend: unknown backend"):
        capwatch.replay(cell, path, backend="nope")
    t = trajectory_array(path)[:5]
    t[3, 0] = t[1, 0]
    # Named by the array's row and column, at no line: the reader's line 5 was that of the CSV
    # written from the array, which the caller never saw.
    with pytest.raises(capwatch.InputError, match=r"^trajectory: row 3, column t: "):
        capwatch.replay(cell, t)
    with pytest.raises(ValueError, match=r"^trajectory: expected shape \(N, 13\)"):
        capwatch.replay(cell, t[:, :12].copy())


def test_cell_watchdog_steps_give_the_replays_verdicts(root, cell):
    # Proves CellWatchdog.step is the runtime replay runs: stepping the samples of a trajectory
    # gives the replay's cycles (the first sample primes), and a NaN joint is a STOP, not an error.
    path = str(root / "data/trajectories/collide_s5.csv")
    traj = trajectory_array(path)
    res = capwatch.replay(cell, path, backend="paper", criterion="paper")
    # The runtime says what the paper's solver is before it runs (the service's note); a replay,
    # which measures it, does not.
    with pytest.warns(UserWarning, match=r"^backend paper: the paper's solver as written"):
        w = capwatch.CellWatchdog(cell, backend="paper", criterion="paper")
    first = w.step(traj[0, 0], traj[0, 1:])
    assert first["primed"] and first["stop"] and first["reason"] == "no_history"
    for row, c in zip(traj[1:], res.cycles):
        v = w.step(row[0], row[1:].reshape(2, 6))
        assert (v["stop"], v["reason"], v["pair"]) == (c["stop"], c["reason"], c["pair"])
        assert (np.isnan(v["margin"]) and np.isnan(c["margin"])) or v["margin"] == c["margin"]
    q = traj[-1, 1:].copy()
    q[7] = np.nan
    v = w.step(traj[-1, 0] + 0.004, q)
    assert v["stop"] and v["reason"] == "invalid_input" and v["detail"].startswith("r2.")
    with pytest.raises(ValueError, match=r"^q: "):
        w.step(1e3, np.zeros(5))
    with pytest.raises(capwatch.InputError, match="^--skip-policy: "):
        capwatch.CellWatchdog(cell, skip_policy="never")


def test_a_cell_watchdog_runs_no_library_that_can_take_the_interpreter_down(cell):
    # Proves CellWatchdog refuses, as the service does, a backend that is not crash-safe run
    # unguarded (fcl-gjk aborts on some pairs, which would end the interpreter with the watchdog
    # in it), and runs the same backend guarded by default.
    for backend in ("fcl-gjk", "bullet-gjk", "libccd"):
        with pytest.raises(capwatch.InputError,
                           match=f"^--backend: backend '{backend}' is not crash-safe .*Python "
                                 "interpreter down\\) and --guard off runs it unguarded"):
            capwatch.CellWatchdog(cell, backend=backend, guard="off")
    # fcl-gjk runs guarded, and says first that its GJK has called overlapping capsules clear.
    with pytest.warns(UserWarning, match=r"^backend fcl-gjk: FCL's GJK/EPA .* capsules that overlap"):
        w = capwatch.CellWatchdog(cell, backend="fcl-gjk")
    assert w.step(0.0, np.zeros(12))["primed"]
    assert capwatch.CellWatchdog(cell, backend="exact", guard="off").backend == "exact"


def test_a_keyword_the_choices_leave_without_effect_is_a_warning(root, cell):
    # Proves kappa_max for a backend that is not paper, and bound_speeds under the paper criterion,
    # are said as a UserWarning naming the keyword (they were taken without a word); where they
    # have an effect nothing is said.
    import warnings
    with pytest.warns(UserWarning, match=r"^kappa_max has no effect: it is the paper backend's"):
        capwatch.Backend("exact", kappa_max=100.0)
    with pytest.warns(UserWarning, match=r"^bound_speeds has no effect"):
        capwatch.CellWatchdog(cell, backend="exact", bound_speeds="limits")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        capwatch.Backend("paper", kappa_max=100.0)
        capwatch.CellWatchdog(cell, backend="exact", criterion="bound", bound_speeds="limits")


def test_step_reads_rows_only_of_robots_with_equal_joint_counts(root, tmp_path):
    # Proves a (robots, joints) sample is refused where the robots have different joint counts: a
    # (2, 6) array for a 5-joint and a 7-joint robot was re-cut into 5 + 7 joints (row 0's sixth
    # value became r2.q1) and answered GO. Cell.fk already refused that shape; the flat sample is
    # still taken.
    src = (root / "data/robots/irb120_dh.ini").read_text().split("[joint]")
    head, joints = src[0], ["[joint]" + j for j in src[1:]]
    (tmp_path / "r5.ini").write_text(head + "".join(joints[:5]))
    (tmp_path / "r7.ini").write_text(head + "".join(joints) + joints[5].replace("joint_6", "joint_7"))
    caps = (root / "data/robots/irb120.capsules.ini").read_text()
    (tmp_path / "c5.ini").write_text(caps.replace("link6_radius_m = 0.025\n", ""))
    (tmp_path / "c7.ini").write_text(caps + "link7_radius_m = 0.02\n")
    (tmp_path / "cell.ini").write_text(
        "[robot]\nname = r1\nmodel = r5.ini\ncapsules = c5.ini\nbase_xyz_m = 0, 0, 0\n"
        "[robot]\nname = r2\nmodel = r7.ini\ncapsules = c7.ini\nbase_xyz_m = 1, 0, 0\n"
        "base_rpy_rad = 0, 0, 3.141592653589793\n")
    mixed = capwatch.Cell.load(tmp_path / "cell.ini")
    assert list(mixed.joints_per_robot) == [5, 7]
    w = capwatch.CellWatchdog(mixed, backend="exact")
    assert w.step(0.0, np.zeros(12))["primed"]
    with pytest.raises(ValueError, match=r"^q: the robots have different numbers of joints"):
        w.step(0.004, np.zeros((2, 6)))
    with pytest.raises(ValueError, match=r"^q: "):
        mixed.fk(np.zeros((2, 6)))
    assert w.step(0.004, np.zeros(12))["reason"] != "invalid_input"


def test_masked_arrays_are_refused_not_read_as_their_data(root, cell):
    # Proves a masked array is a TypeError naming the argument wherever an array is taken: its
    # masked entries (missing joints, a missing capsule) were read as the numbers underneath, and a
    # missing joint gave GO.
    q = np.ma.masked_array(np.zeros(12), mask=[True] + [False] * 11)
    w = capwatch.CellWatchdog(cell, backend="exact")
    w.step(0.0, np.zeros(12))
    with pytest.raises(TypeError, match=r"^q: a masked array is not accepted"):
        w.step(0.004, q)
    with pytest.raises(TypeError, match=r"^q: a masked array is not accepted"):
        cell.fk(q)
    capsules = np.ma.masked_all((1, 7))
    other = np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 0.1]])
    with pytest.raises(TypeError, match=r"^a: a masked array is not accepted"):
        capwatch.Backend("exact").distance_batch(capsules, other)
    with pytest.raises(TypeError, match=r"^a: a masked array is not accepted"):
        capwatch.Backend("exact").distance(capsules[0], other[0])


def test_numbers_and_flags_are_not_converted_silently(root, cell, tiny_config):
    # Proves docs/python.md's "nothing is converted silently" for scalars: None is no flag (it
    # turned the limit check off), True is no number (response_time=True was 1 s), a float is no
    # integer (shard=(1.7, 3.2) ran 1/3, substeps=2.0), a one-element array is no time, and a bool
    # in a capsule's list is no radius; ints,
    # numpy numbers and numpy.bool_ are still taken.
    safe = str(root / "data/trajectories/safe_s6.csv")
    q = cell.upper_limits + 1.0
    with pytest.raises(TypeError):
        cell.fk(q, enforce_limits=None)
    assert cell.fk(np.zeros(12), enforce_limits=np.bool_(True)).shape == (12, 7)
    with pytest.raises(TypeError):
        capwatch.Backend("paper", kappa_max=True)
    assert capwatch.Backend("paper", kappa_max=1000).kappa_max == 1000.0
    assert capwatch.Backend("paper", kappa_max=np.float32(1000)).kappa_max == 1000.0
    with pytest.raises(TypeError):
        capwatch.replay(cell, safe, response_time=True)
    with pytest.raises(TypeError):
        capwatch.replay(cell, safe, substeps=2.0)
    capwatch.replay(cell, safe, substeps=np.int64(2))
    w = capwatch.CellWatchdog(cell, backend="exact")
    with pytest.raises(TypeError):
        w.step(np.array([0.0]), np.zeros(12))
    assert w.step(np.float32(0.0), np.zeros(12))["primed"]
    for shard in [(1.7, 3.2), (True, 2), (0, 2, 5)]:
        with pytest.raises(TypeError, match=r"^shard: "):
            capwatch.experiment_args(tiny_config, shard=shard)
    assert capwatch.experiment_args(tiny_config, shard=(np.int64(1), 3))[-1] == "1/3"
    # A boolean override is the true/false the config's yes/no keys read, which no number key
    # does (as 1/0, pairs.count=True ran with a count of 1).
    args = capwatch.experiment_args(tiny_config, {"trajectories.checked": False})
    assert args[2:4] == ["--trajectories.checked", "false"]
    # A capsule given as a list that holds a bool: True was taken as radius 1.
    b = capwatch.Backend("exact")
    for capsule in ([0, 0, 0, 1, 0, 0, True], (0.0, 0, 0, 1, 0, 0, np.bool_(False))):
        with pytest.raises(TypeError, match=r"^a: value 6 is a bool, not a number"):
            b.distance(capsule, [0.5, -0.5, 1, 0.5, 0.5, 1, 0.2])
    assert b.distance([0, 0, 0, 1, 0, 0, 1], [0.5, -0.5, 1, 0.5, 0.5, 1, 0.2]).distance == -0.2


def test_pair_name_names_two_different_components_and_refuses_the_rest(cell):
    # Proves pair_name is the name the CLI's files use for a pair, and only for a pair: two
    # different components of the cell; a bad index or a component paired with itself names its
    # argument.
    names = cell.component_names
    a, b = (int(x) for x in cell.pairs[0])
    assert cell.pair_name(a, b) == f"{names[a]}-{names[b]}"
    assert cell.pair_name(np.uint32(a), np.int64(b)) == cell.pair_name(a, b)
    n = len(names)
    with pytest.raises(ValueError, match=rf"^a: -1 is not a component index of the cell \(0 to {n - 1}\)"):
        cell.pair_name(-1, b)
    with pytest.raises(ValueError, match=rf"^b: {n} is not a component index"):
        cell.pair_name(a, n)
    with pytest.raises(ValueError, match="^b: the same component as a"):
        cell.pair_name(a, a)
    with pytest.raises(TypeError):
        cell.pair_name(True, b)
    # An int beyond 64 bits is named as given (it was a TypeError listing the signature).
    with pytest.raises(ValueError, match=rf"^a: {2**70} is not a component index"):
        cell.pair_name(2**70, b)


def test_an_integer_keyword_beyond_64_bits_is_named_at_its_limit(root, cell):
    # Proves substeps=2**70 is the InputError of the limit substeps, naming the number as given,
    # as 2**40 is: pybind11 raised a TypeError that listed the function's signature.
    for v in (2**70, -2**70, 2**40):
        with pytest.raises(capwatch.InputError, match=rf"^--substeps: '?{v}'? .*limit substeps"):
            capwatch.replay(cell, str(root / "data/trajectories/safe_s6.csv"), substeps=v)
    # Past the digits Python writes out as text (4300 by default), named by its side.
    with pytest.raises(capwatch.InputError, match=r"^--substeps: 'an integer above 2\*\*63'"):
        capwatch.replay(cell, str(root / "data/trajectories/safe_s6.csv"), substeps=10**5000)
    with pytest.raises(ValueError, match=r"^a: an integer below -2\*\*63 is not a component index"):
        cell.pair_name(-10**5000, 1)


def test_one_watchdog_shared_by_threads_answers_each_call_with_its_own_verdict(cell):
    # Proves that calls on one CellWatchdog from two threads are taken one at a time and each gets
    # its own verdict: thread A sends only NaN samples, which must all be STOP invalid_input with
    # A's detail, while thread B sends good ones. Without the lock, the step ran with the GIL
    # released and the dict was built from the verdict the other thread was rewriting: some of A's
    # NaN samples were answered GO (9 and 156 of 20,000 in two runs), and a detail text read while
    # it was freed crashed the interpreter.
    import itertools
    import threading

    w = capwatch.CellWatchdog(cell, backend="exact")
    clock = itertools.count()
    lock = threading.Lock()

    def next_t():
        with lock:
            return next(clock) * 1e-4

    bad = np.zeros(12)
    bad[0] = np.nan
    wrong = []
    done = threading.Event()

    def a():
        for _ in range(20000):
            r = w.step(next_t(), bad)
            if not r["stop"] or r["reason"] != "invalid_input" or not r["detail"].startswith("r1.q1=nan"):
                wrong.append(r)
        done.set()

    def b():
        while not done.is_set():
            w.step(next_t(), np.zeros(12))

    threads = [threading.Thread(target=b), threading.Thread(target=a)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert wrong == []


def test_a_candidate_file_that_leaves_out_pairs_that_can_touch_is_a_warning(root, tmp_path):
    # Proves Cell.load says, as the CLI's note, that a candidate file joining the robots only by a
    # pair that can never touch leaves the 22 pairs that can unwatched (a CellWatchdog on it never
    # stopped on collide_s5), and that the shipped file says nothing.
    import warnings

    one = tmp_path / "one_pair.csv"
    one.write_text("a,b\nr1.link1,r2.link1\n")
    with pytest.warns(UserWarning, match=r"leaves out 22 pairs of two robots whose reach bounds meet"):
        capwatch.Cell.load(str(root / "data/cells/two_irb120.ini"), candidates=str(one))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        capwatch.Cell.load(str(root / "data/cells/two_irb120.ini"),
                           candidates=str(root / "data/cells/two_irb120.candidates.csv"))


def test_a_safety_reserve_the_cells_pairs_do_not_keep_is_a_warning(root, cell):
    # Proves CellWatchdog(safety=S) warns that Cell.load's candidates (pruned at the reach margin
    # 0) leave out the pairs that can come within S, so that eq. (3) keeps no S for them (at
    # S = 0.1 m: r1.link2-r2.link3, which comes within 0.084 m), and that S = 0 says nothing.
    import warnings

    with pytest.warns(UserWarning, match=r"leaves out 2 pairs of two robots whose reach bounds "
                                         r"come within the safety reserve S = 0\.1 m"):
        capwatch.CellWatchdog(cell, backend="exact", safety=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        capwatch.CellWatchdog(cell, backend="exact")
