"""Backends from Python against the CLI, batch against scalar, and every error class."""

import io
from pathlib import Path

import numpy as np
import pytest

import capwatch

ROOT_CELL = Path(__file__).resolve().parents[2] / "data" / "cells" / "two_irb120.ini"
STATUS_NAMES = {s.name for s in capwatch.Status.__members__.values()}


def demo_rows(root):
    return np.loadtxt(root / "data" / "pairs" / "demo.csv", delimiter=",", skiprows=1)


def test_backends_list_equals_the_cli(run_cli):
    # Proves capwatch.backends() is the registry `capwatch backends` prints: same names, libraries,
    # versions, descriptions and crash-safety, in the same order; and simd_target()/simd_targets()
    # are the kernel's target line it ends with ("# simd", the target in use, the available ones).
    lines = run_cli("backends").stdout.splitlines()
    expected = [line.split("\t") for line in lines if not line.startswith("#")]
    got = [[b["name"], b["library"], b["version"], b["description"],
            "yes" if b["crash_safe"] else "no"] for b in capwatch.backends()]
    assert got == expected
    simd = [line.split("\t") for line in lines if line.startswith("# simd")]
    assert simd == [["# simd", capwatch.simd_target(), ",".join(capwatch.simd_targets()) or "none"]]


@pytest.mark.parametrize("name", [b["name"] for b in capwatch.backends()])
def test_batch_on_the_demo_pairs_equals_capwatch_pairs(root, run_cli, name):
    # Proves distance_batch on numpy rows gives the CLI's answers on the demo pairs bit for bit:
    # status, case, every number (NaN where the CLI writes nan), for every compiled backend.
    out = run_cli("pairs", "--backend", name, "--input", root / "data/pairs/demo.csv").stdout
    header = out.splitlines()[0].split(",")
    cli_rows = [dict(zip(header, line.split(","))) for line in out.splitlines()[1:]]
    d = demo_rows(root)
    r = capwatch.Backend(name).distance_batch(np.ascontiguousarray(d[:, :7]),
                                              np.ascontiguousarray(d[:, 7:]))
    assert len(r) == len(cli_rows) == len(d)
    for i, row in enumerate(cli_rows):
        assert capwatch.Status(int(r.status[i])).name == row["status"], i
        assert int(r.case_id[i]) == int(row["case"]), i
        for key, value in [("distance", r.distance[i]), ("axis_distance", r.axis_distance[i]),
                           ("condition", r.condition[i]), ("pax", r.point_a[i, 0]),
                           ("pay", r.point_a[i, 1]), ("paz", r.point_a[i, 2]),
                           ("pbx", r.point_b[i, 0]), ("pby", r.point_b[i, 1]),
                           ("pbz", r.point_b[i, 2])]:
            expected = float(row[key])
            assert (np.isnan(value) and np.isnan(expected)) or value == expected, (i, key)


def random_pairs(n, seed=7):
    rng = np.random.default_rng(seed)
    a = np.hstack([rng.uniform(-1, 1, (n, 6)), rng.uniform(0, 0.2, (n, 1))])
    b = np.hstack([rng.uniform(-1, 1, (n, 6)), rng.uniform(0, 0.2, (n, 1))])
    # Some exactly parallel and zero-length pairs, the paper solver's special statuses.
    b[:5, 3:6] = b[:5, 0:3] + (a[:5, 3:6] - a[:5, 0:3])
    a[5:8, 3:6] = a[5:8, 0:3]
    return a, b


@pytest.mark.parametrize("name", ["paper", "exact", "reference"])
def test_batch_equals_scalar_and_index_form_equals_row_form(name):
    # Proves the batch is the scalar query pair by pair (every field; bit for bit where the backend's
    # batch is its scalar loop, and for exact's vectorised batch within its documented last-bit
    # rounding (witness points within the 1e-12 m bound of exact, any valid closest pair where
    # the closest points are not unique), and that the
    # (capsules, pairs) form answers the same pairs as the (a, b) form.
    a, b = random_pairs(300)
    backend = capwatch.Backend(name)
    r = backend.distance_batch(a, b)
    vectorised = name == "exact"
    for i in range(len(a)):
        s = backend.distance(a[i], b[i])
        assert int(r.status[i]) == int(s.status)
        assert r.case_id[i] == s.case_id
        for batch, one in [(r.distance[i], s.distance), (r.axis_distance[i], s.axis_distance),
                           (r.condition[i], s.condition), (r.mu_a[i], s.mu_a),
                           (r.mu_b[i], s.mu_b)]:
            if vectorised and np.isfinite(one):
                assert abs(batch - one) <= 2e-15 * max(1.0, abs(one))
            else:
                assert (np.isnan(batch) and np.isnan(one)) or batch == one
        if not vectorised:
            np.testing.assert_array_equal(r.point_a[i], s.point_a)
            np.testing.assert_array_equal(r.point_b[i], s.point_b)
        elif i >= 5:  # pairs 0..4 are parallel: any closest pair of points is an answer
            np.testing.assert_allclose(r.point_a[i], s.point_a, rtol=0, atol=1e-12)
            np.testing.assert_allclose(r.point_b[i], s.point_b, rtol=0, atol=1e-12)
        else:
            gap = np.linalg.norm(r.point_a[i] - r.point_b[i])
            assert abs(gap - s.axis_distance) <= 1e-15
    capsules = np.vstack([a, b])
    pairs = np.stack([np.arange(len(a)), np.arange(len(a)) + len(a)], axis=1)
    r2 = backend.distance_batch(capsules, pairs)
    np.testing.assert_array_equal(r2.distance, r.distance)
    np.testing.assert_array_equal(r2.status, r.status)
    np.testing.assert_array_equal(r2.point_b, r.point_b)
    if name == "paper":
        assert {capwatch.Status(int(s)).name for s in r.status} >= {"ok", "parallel", "degenerate"}


def test_exact_is_within_the_bound_of_reference():
    # Proves the numbers are the library's: exact within 1e-12 m of the reference oracle (the bound
    # its C++ tests require) on random pairs.
    a, b = random_pairs(2000, seed=11)
    e = capwatch.Backend("exact").distance_batch(a, b)
    ref = capwatch.Backend("reference").distance_batch(a, b)
    assert np.all(e.status == int(capwatch.Status.ok))
    assert np.max(np.abs(e.distance - ref.distance)) <= 1e-12


def test_a_capsule_outside_the_domain_fails_instead_of_answering():
    # Proves a coordinate beyond 1e6 m or a NaN gives status failed with NaN numbers (the library's
    # domain check), never an ok answer and never a crash.
    a, b = random_pairs(3)
    a[0, 0] = 2e6
    a[1, 6] = np.nan
    r = capwatch.Backend("exact").distance_batch(a, b)
    assert [capwatch.Status(int(s)) for s in r.status[:2]] == [capwatch.Status.failed] * 2
    assert np.isnan(r.distance[:2]).all() and r.status[2] == int(capwatch.Status.ok)


def test_bad_backend_options_raise_input_error_with_the_cli_message(run_cli):
    # Proves the CLI's InputError arrives as capwatch.InputError with the same one-line message
    # (the CLI prints it after "capwatch pair: ").
    cases = [(("nope",), {}, ["--backend", "nope"]),
             (("paper",), {"kappa_max": -1.0}, ["--backend", "paper", "--kappa-max", "-1"]),
             (("paper",), {"guard": "sometimes"}, ["--backend", "paper", "--guard", "sometimes"]),
             (("paper",), {"guard_timeout": 1e9}, ["--backend", "paper", "--guard-timeout", "1e9"])]
    for args, kwargs, flags in cases:
        with pytest.raises(capwatch.InputError) as e:
            capwatch.Backend(*args, **kwargs)
        r = run_cli("pair", *flags, "--a", "0,0,0,1,0,0,1", "--b", "0,0,0,1,0,0,1", check=False)
        assert r.returncode == 2
        assert r.stderr == "capwatch pair: %s\n" % e.value
        assert "\n" not in str(e.value)


def test_wrong_arrays_raise_type_or_value_error_naming_the_argument():
    # Proves shapes, dtypes, non-contiguous arrays and bad indices are refused by argument name,
    # without converting anything silently and without crashing.
    backend = capwatch.Backend("exact")
    a, b = random_pairs(4)
    with pytest.raises(TypeError, match="^a: .*float64"):
        backend.distance_batch(a.astype(np.float32), b)
    with pytest.raises(TypeError, match="^a: "):
        backend.distance_batch(a.tolist(), b)
    with pytest.raises(ValueError, match=r"^b: expected shape \(N, 7\), got \(4, 6\)"):
        backend.distance_batch(a, b[:, :6].copy())
    # Integer capsule rows as b: a TypeError naming b, as docs/python.md says (it was taken for a
    # mis-shaped index array: "pairs: expected shape (K, 2)").
    with pytest.raises(TypeError, match=r"^b: an integer \(N, 7\) array: capsule rows are float64"):
        backend.distance_batch(a, np.zeros((4, 7), dtype=int))
    with pytest.raises(ValueError, match="^b: has 3 rows, a has 4"):
        backend.distance_batch(a, b[:3].copy())
    with pytest.raises(ValueError, match="^a: .*C-contiguous"):
        backend.distance_batch(np.asfortranarray(a), b)
    caps = np.vstack([a, b])
    with pytest.raises(ValueError, match=r"^pairs: index 8 in row 1 is outside \[0, 8\)"):
        backend.distance_batch(caps, np.array([[0, 1], [2, 8]]))
    with pytest.raises(ValueError, match="^pairs: index -1"):
        backend.distance_batch(caps, np.array([[0, -1]]))
    # An unsigned index is named as given (2**63 was named -9223372036854775808).
    with pytest.raises(ValueError, match=r"^pairs: index 9223372036854775808 in row 0 is outside"):
        backend.distance_batch(caps, np.array([[0, 2**63]], dtype=np.uint64))
    with pytest.raises(ValueError, match=r"^pairs: expected shape \(K, 2\)"):
        backend.distance_batch(caps, np.array([0, 1]))
    with pytest.raises(ValueError, match="^a: expected 7 numbers"):
        backend.distance([0, 0, 0], b[0])
    with pytest.raises(ValueError, match=r"^a: expected 7 numbers x0, .*, got shape \(7, 1\)$"):
        backend.distance(np.zeros((7, 1)), b[0])
    with pytest.raises(TypeError, match="^b: "):
        backend.distance(a[0], "seven")
    empty = backend.distance_batch(np.empty((0, 7)), np.empty((0, 7)))
    assert len(empty) == 0 and empty.point_a.shape == (0, 3)


def test_an_unpickled_float64_array_is_accepted_and_a_byte_swapped_one_refused():
    # Proves an array that went through pickle (as every array a Dask worker or a multiprocessing
    # pool hands back; it holds its own float64 descriptor, not numpy's shared one) is a float64
    # array to every numpy entry point, with the same answers, while a big-endian array, which is
    # not native float64, is still refused.
    import pickle

    backend = capwatch.Backend("exact")
    a, b = random_pairs(5)
    a2, b2 = pickle.loads(pickle.dumps(a)), pickle.loads(pickle.dumps(b))
    assert a2.dtype is not np.dtype(np.float64)
    np.testing.assert_array_equal(backend.distance_batch(a2, b2).distance,
                                  backend.distance_batch(a, b).distance)
    with pytest.raises(TypeError, match="^a: expected dtype float64, got >f8"):
        backend.distance_batch(a.astype(">f8"), b)
    cell = capwatch.Cell.load(str(ROOT_CELL))
    q = np.zeros(cell.num_joints)
    q2 = pickle.loads(pickle.dumps(q))
    np.testing.assert_array_equal(cell.fk(q2), cell.fk(q))
    watchdog = capwatch.CellWatchdog(cell, backend="exact")
    assert watchdog.step(0.0, q2)["reason"] == "no_history"
    assert watchdog.step(0.004, q2)["verdict"] == "go"


def test_a_float_index_array_and_non_numbers_as_a_capsule_are_refused_by_name():
    # Proves a (K, 2) index array of floats or booleans is refused as `pairs` with a TypeError
    # (it was taken for a capsule array and refused for its shape under the name b), and that
    # one capsule of None, strings, booleans or complex numbers is refused instead of converted
    # (None became NaN, '0' became 0, True became 1).
    backend = capwatch.Backend("exact")
    a, b = random_pairs(4)
    caps = np.vstack([a, b])
    with pytest.raises(TypeError, match="^pairs: expected an integer dtype, got float64"):
        backend.distance_batch(caps, np.array([[0.0, 4.0]]))
    with pytest.raises(TypeError, match="^pairs: expected an integer dtype, got bool"):
        backend.distance_batch(caps, np.array([[True, False]]))
    for bad in ([None] * 7, ["0"] * 7, np.zeros(7) + 1j, np.array([True] * 7)):
        with pytest.raises(TypeError, match="^a: expected 7 real numbers"):
            backend.distance(bad, b[0])
    with pytest.raises(TypeError, match="^a: value 0 is a bool, not a number"):
        backend.distance([True] * 7, b[0])
    np.testing.assert_array_equal(
        backend.distance(a[0].astype(np.float32).tolist(), b[0]).distance,
        backend.distance(a[0].astype(np.float32).astype(np.float64), b[0]).distance)
    assert backend.distance([0, 0, 0, 1, 0, 0, 0], [0, 1, 0, 1, 1, 0, 0]).distance == 1.0


def test_out_overwrites_an_earlier_result_in_place():
    # Proves distance_batch(..., out=r) writes the new answers into r's own arrays (no new arrays)
    # and equals a fresh batch, and that an out of another size is refused.
    backend = capwatch.Backend("exact")
    a, b = random_pairs(50)
    first = backend.distance_batch(a, b)
    buffer = first.distance
    again = backend.distance_batch(b, a, out=first)
    assert again.distance is buffer
    fresh = backend.distance_batch(b, a)
    np.testing.assert_array_equal(again.distance, fresh.distance)
    np.testing.assert_array_equal(again.point_a, fresh.point_a)
    with pytest.raises(ValueError, match="^out: has 50 entries, the batch has 49"):
        backend.distance_batch(a[:49], b[:49], out=first)


def test_a_guarded_batch_fails_only_the_pair_the_library_cannot_answer(run_cli, tmp_path):
    # Proves Backend.distance_batch follows `capwatch pairs`'s rule (one function for both): one
    # pair that aborts FCL's GJK (collinear caps touching) among 300 fails alone, the other 299
    # are answered, as the CLI answers them; before, every pair of the chunk failed.
    if "fcl-gjk" not in [b["name"] for b in capwatch.backends()]:
        pytest.skip("fcl-gjk is not compiled into this build")
    good = [0, 0, 0, 1, 0, 0, 0.1, 0.5, -0.5, 1, 0.5, 0.5, 1, 0.2]
    bad = [0, 0, 0, 1, 0, 0, 0.5, 2, 0, 0, 3, 0, 0, 0.5]
    rows = np.array([good] * 150 + [bad] + [good] * 149, dtype=float)
    path = tmp_path / "rows.csv"
    path.write_text("ax0,ay0,az0,ax1,ay1,az1,ar,bx0,by0,bz0,bx1,by1,bz1,br\n" +
                    "".join(",".join(repr(float(v)) for v in r) + "\n" for r in rows))
    cli = run_cli("pairs", "--backend", "fcl-gjk", "--input", path, check=False)
    cli_failed = [i for i, line in enumerate(cli.stdout.splitlines()[1:]) if ",failed," in line]
    r = capwatch.Backend("fcl-gjk").distance_batch(np.ascontiguousarray(rows[:, :7]),
                                                   np.ascontiguousarray(rows[:, 7:]))
    failed = [i for i in range(len(rows)) if r.status[i] == int(capwatch.Status.failed)]
    assert failed == cli_failed == [150]
