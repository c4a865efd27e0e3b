"""The experiment runner from Python and the Dask sweep: the CLI's files, its errors, and the merge
identity of shards run as Dask tasks."""

import json
import os
import subprocess
import sys
import textwrap

import pytest

import capwatch
import capwatch.dask
from conftest import RUN_SPECIFIC, folder_files


def deterministic(files):
    return {k: v for k, v in files.items() if k not in RUN_SPECIFIC}


def revision(files):
    for line in files["run.txt"].decode().splitlines():
        if line.startswith("git_revision = "):
            return line.split(" = ", 1)[1].encode()
    raise AssertionError("run.txt names no git_revision")


def as_built_by(files, other):
    """files with the recorded revision of the binary that wrote them replaced by that of other's
    (the CLI and the module record their own build; a partial rebuild can leave them apart)."""
    return {k: v.replace(revision(files), revision(other)) for k, v in files.items()}


def test_run_experiment_writes_the_files_of_capwatch_experiment(run_cli, tiny_config, tmp_path):
    # Proves capwatch.run_experiment is `capwatch experiment`: the same bytes in every file that
    # holds no timings, and the returned summary is the folder's summary.json; an override is
    # the --section.key flag (another seed changes the rows, so the comparison can fail).
    run_cli("experiment", "--config", tiny_config, "--out", tmp_path / "cli")
    summary = capwatch.run_experiment(tiny_config, out=tmp_path / "py", threads=2)
    cli_files, py_files = folder_files(tmp_path / "cli"), folder_files(tmp_path / "py")
    cli_files = as_built_by(cli_files, py_files)
    assert set(cli_files) == set(py_files)
    assert deterministic(py_files) == deterministic(cli_files)
    assert summary == json.loads(py_files["summary.json"])
    capwatch.run_experiment(tiny_config, {"experiment.seed": 6}, tmp_path / "seed6")
    assert (tmp_path / "seed6/distances.csv").read_bytes() != py_files["distances.csv"]
    # A boolean override reaches the config as the true/false its yes/no keys read; a number key
    # refuses it (as 1/0, pairs.count=True ran with a count of 1).
    capwatch.run_experiment(tiny_config, {"trajectories.checked": True}, tmp_path / "checked")
    # Recorded as the 1 it means: the run's config.ini is the one of the default, 1.
    assert "\nchecked = 1\n" in (tmp_path / "checked/config.ini").read_text()
    with pytest.raises(capwatch.InputError, match=r"pairs\.count"):
        capwatch.run_experiment(tiny_config, {"pairs.count": True}, tmp_path / "bool_count")


def test_experiment_errors_are_the_clis(run_cli, tiny_config, tmp_path):
    # Proves a bad key, a bad value and a bad shard raise InputError with the CLI's message.
    for overrides, flags, shard in [({"pairs.conut": 3}, ["--pairs.conut", "3"], None),
                                    ({"pairs.count": -1}, ["--pairs.count", "-1"], None),
                                    ({}, ["--shard", "3/2"], "3/2")]:
        with pytest.raises(capwatch.InputError) as e:
            capwatch.run_experiment(tiny_config, overrides, tmp_path / "o", shard=shard)
        r = run_cli("experiment", "--config", tiny_config, *flags, "--out", tmp_path / "o",
                    check=False)
        assert r.returncode == 2 and r.stderr == "capwatch experiment: %s\n" % e.value
    with pytest.raises(capwatch.InputError, match="have 1 of 2 shards; missing 1/2$"):
        capwatch.run_experiment(tiny_config, out=tmp_path / "s0", shard=(0, 2))
        capwatch.merge([str(tmp_path / "s0")], str(tmp_path / "m"))


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    # Two single-threaded workers in this process (the runner releases the GIL), so that the test
    # needs no worker start-up of its own; the shards still run as Dask tasks. TCP on the loopback
    # so that the sweep module's own process can connect to the scheduler.
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  protocol="tcp", host="127.0.0.1",
                                  dashboard_address=None) as c:
        yield c


def test_dask_sweep_merges_into_exactly_the_single_run(cluster, tiny_config, tmp_path):
    # Proves the Dask sweep's contract: three shards run as tasks on a two-worker LocalCluster
    # and merged equal the single run byte for byte in every file but the timings, with the same
    # set of files, and progress is reported once per shard.
    import distributed

    capwatch.run_experiment(tiny_config, out=tmp_path / "one")
    seen = []
    with distributed.Client(cluster) as client:
        summary = capwatch.dask.run_experiment(
            tiny_config, client, shards=3, out=tmp_path / "merged",
            progress=lambda done, total, index, elapsed: seen.append((done, total, index)))
    one, merged = folder_files(tmp_path / "one"), folder_files(tmp_path / "merged")
    assert set(one) == set(merged)
    assert deterministic(merged) == deterministic(one)
    assert summary == json.loads(one["summary.json"])
    assert sorted(i for _, _, i in seen) == [0, 1, 2] and [d for d, _, _ in seen] == [1, 2, 3]
    assert not [p for p in os.listdir(tmp_path) if ".shards-" in p]  # shard folders removed


def test_dask_sweep_hands_force_to_every_shard(cluster, tiny_config, tmp_path, monkeypatch):
    # Proves force= reaches the runner of every shard (the shipped sensitivity suite is estimated
    # above 1 GiB, which every shard refused for want of it): the in-process workers call
    # capwatch.run_experiment, recorded here, with force=True, and the sweep still merges.
    import distributed

    seen = []
    original = capwatch.run_experiment

    def recording(*args, **kwargs):
        seen.append(kwargs.get("force"))
        return original(*args, **kwargs)

    monkeypatch.setattr(capwatch, "run_experiment", recording)
    with distributed.Client(cluster) as client:
        capwatch.dask.run_experiment(tiny_config, client, shards=2, out=tmp_path / "forced",
                                     progress=False, force=True)
    assert seen == [True, True]
    assert (tmp_path / "forced" / "summary.json").exists()


def test_a_sigterm_during_a_dask_sweep_removes_the_shard_folders(tiny_config, tmp_path):
    # Proves that a sweep ended by SIGTERM (here sent by the process to itself when the first
    # shard is back, so that the test does not depend on timing) exits with status 143 through
    # its clean-up: no <out>.shards-* folder and no output folder are left.
    pytest.importorskip("distributed")
    script = textwrap.dedent("""
        import os, signal, sys, distributed, capwatch, capwatch.dask
        def first(done, total, index, elapsed):
            if done == 1:
                os.kill(os.getpid(), signal.SIGTERM)
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                      dashboard_address=None) as cluster:
            with distributed.Client(cluster) as client:
                capwatch.dask.run_experiment(sys.argv[1], client, shards=2, out=sys.argv[2],
                                             progress=first)
        sys.exit(0)
    """)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    out = tmp_path / "killed"
    r = subprocess.run([sys.executable, "-c", script, str(tiny_config), str(out)],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 143, r.stderr
    assert not [p for p in os.listdir(tmp_path) if ".shards-" in p]
    assert not out.exists()


def test_sweep_module_runs_against_a_scheduler(cluster, run_cli, tiny_config, tmp_path):
    # Proves `python3 -m capwatch.sweep --scheduler ADDRESS` runs the sweep on that cluster and
    # writes the merged folder (equal to a single run), printing a progress line per shard;
    # a bad config key exits 2 with the CLI's message.
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    out = tmp_path / "sweep"
    r = subprocess.run([sys.executable, "-m", "capwatch.sweep", "--scheduler",
                        cluster.scheduler_address, "--config", str(tiny_config), "--shards", "2",
                        "--out", str(out), "--set", "experiment.seed=5"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("capwatch.dask: shard ") == 2
    capwatch.run_experiment(tiny_config, out=tmp_path / "one")
    assert deterministic(folder_files(out)) == deterministic(folder_files(tmp_path / "one"))
    bad = subprocess.run([sys.executable, "-m", "capwatch.sweep", "--scheduler",
                          cluster.scheduler_address, "--config", str(tiny_config), "--shards",
                          "2", "--out", str(tmp_path / "bad"), "--set", "pairs.conut=1"],
                         capture_output=True, text=True, env=env, timeout=300)
    cli = run_cli("experiment", "--config", tiny_config, "--pairs.conut", "1", check=False)
    assert bad.returncode == 2 == cli.returncode
    assert bad.stderr == cli.stderr.replace("capwatch experiment: ", "capwatch.sweep: ")


def test_sweep_module_refuses_bad_arguments_in_one_line(cluster, tiny_config, tmp_path):
    # Proves the sweep module's bad arguments end in one line on stderr and an exit code, never a
    # traceback or a hang: no workers (a LocalCluster of 0 workers took the tasks and never ran
    # them), a shard count outside the runner's limit (a ValueError traceback; then named as the
    # runner's --shard, now as shards), a config that does not exist, an output that
    # cannot be written (a traceback, after the tasks were sent; now bad input before any task is
    # sent); and the Python API refuses a
    # shard count that is not an integer instead of truncating it.
    import distributed

    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))

    def sweep(*args):
        return subprocess.run([sys.executable, "-m", "capwatch.sweep", "--config",
                               str(tiny_config), *args], capture_output=True, text=True,
                              env=env, timeout=120)

    for workers in ("0",):
        r = sweep("--local-workers", workers, "--shards", "2", "--out", str(tmp_path / "w"))
        assert r.returncode == 2
        assert r.stderr == "capwatch.sweep: --local-workers: must be at least 1, got %s\n" % workers
    # A key set twice is refused, as the CLI refuses a flag given twice (the second value won).
    r = sweep("--set", "pairs.count=3", "--set", "pairs.count=4", "--local-workers", "1",
              "--shards", "2", "--out", str(tmp_path / "twice"))
    assert r.returncode == 2
    assert r.stderr == "capwatch.sweep: --set: pairs.count is given twice ('3' and '4')\n"
    # A scheduler address Dask cannot read (a ValueError traceback before).
    r = sweep("--scheduler", "nonsense", "--shards", "2", "--out", str(tmp_path / "s"))
    assert r.returncode == 2
    assert r.stderr == ("capwatch.sweep: --scheduler: missing port number in address "
                        "'nonsense'\n"), r.stderr
    r = sweep("--scheduler", cluster.scheduler_address, "--shards", "0", "--out",
              str(tmp_path / "z"))
    assert r.returncode == 2
    assert r.stderr == "capwatch.sweep: shards: '0' is outside the limit shards = [1, 10000]\n"
    # A config that does not exist is named as the config (it was named as "out").
    missing = tmp_path / "nope.ini"
    r = subprocess.run([sys.executable, "-m", "capwatch.sweep", "--config", str(missing),
                        "--scheduler", cluster.scheduler_address, "--shards", "2", "--out",
                        str(tmp_path / "n")], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 2
    assert r.stderr == "capwatch.sweep: %s: config: cannot open file: No such file or directory\n" % missing
    blocker = tmp_path / "file"
    blocker.write_text("")
    r = sweep("--scheduler", cluster.scheduler_address, "--shards", "2", "--out",
              str(blocker / "out"))
    # Bad input, judged before any task is sent (the results folder's own checks).
    assert r.returncode == 2
    assert r.stderr.startswith("capwatch.sweep: ") and r.stderr.count("\n") == 1, r.stderr
    assert "out: cannot create folder" in r.stderr, r.stderr
    assert not (tmp_path / "w").exists() and not (tmp_path / "z").exists()
    # Flags are spelt in full: --shard is not taken for --shards.
    r = sweep("--scheduler", cluster.scheduler_address, "--shard", "2", "--out",
              str(tmp_path / "a"))
    assert r.returncode == 2 and "--shard" in r.stderr, r.stderr
    assert not (tmp_path / "a").exists()
    with distributed.Client(cluster) as client:
        with pytest.raises(TypeError):
            capwatch.dask.run_experiment(tiny_config, client, shards=2.5, out=tmp_path / "f")


def test_dask_sweep_refuses_an_output_that_would_replace_its_config_or_the_current_folder(
        cluster, tiny_config, tmp_path, monkeypatch):
    # Proves the sweep judges its results folder as the CLI does, before any task is sent: a
    # folder that holds the sweep's own config (re-running from OUT/config.ini) was replaced with
    # the config in it, out="" became the current folder, whose files the merge replaced, and
    # someone else's folder was refused only after every shard had run.
    import distributed

    capwatch.run_experiment(tiny_config, out=tmp_path / "res")
    config = tmp_path / "res" / "config.ini"
    before = config.read_bytes()
    work = tmp_path / "cwd"
    work.mkdir()
    (work / "keep.txt").write_text("mine\n")
    monkeypatch.chdir(work)
    with distributed.Client(cluster) as client:
        with pytest.raises(capwatch.InputError, match=r"an input of this command"):
            capwatch.dask.run_experiment(config, client, shards=2, out=tmp_path / "res")
        with pytest.raises(capwatch.InputError, match=r"^out: empty folder name"):
            capwatch.dask.run_experiment(tiny_config, client, shards=2, out="")
        # Someone else's folder (no manifest, a file no experiment writes): refused before the
        # shards ran too (it was refused by the merge, after them).
        theirs = tmp_path / "theirs"
        theirs.mkdir()
        (theirs / "notes.txt").write_text("mine\n")
        with pytest.raises(capwatch.InputError, match=r"is not a capwatch results folder"):
            capwatch.dask.run_experiment(tiny_config, client, shards=2, out=theirs)
        assert sorted(os.listdir(theirs)) == ["notes.txt"]
    assert config.read_bytes() == before
    assert sorted(os.listdir(work)) == ["keep.txt"]
    assert not [p for p in os.listdir(tmp_path) if ".shards-" in p]


def test_merge_takes_path_objects_and_refuses_a_str_as_the_folder_list(tiny_config, tmp_path):
    # Proves merge takes os.PathLike as every other function does (it printed a pybind11 signature
    # dump), and that one str is not read as a list of one-letter folders.
    for i in range(2):
        capwatch.run_experiment(tiny_config, out=tmp_path / ("s%d" % i), shard=(i, 2))
    capwatch.merge([tmp_path / "s0", tmp_path / "s1"], tmp_path / "m")
    assert (tmp_path / "m" / "summary.json").exists()
    with pytest.raises(TypeError, match=r"^dirs: expected a list"):
        capwatch.merge(str(tmp_path / "s0"), tmp_path / "m2")


def test_ctrl_c_stops_run_experiment_and_keeps_the_earlier_results(tiny_config, tmp_path):
    # Proves a SIGINT (Ctrl-C) during capwatch.run_experiment raises KeyboardInterrupt within its
    # next unit of work and leaves an earlier results folder as it was, with no temporary folder:
    # before, the run went on to the end, replaced the folder, and only then raised.
    import signal
    import threading
    import time

    out = tmp_path / "res"
    capwatch.run_experiment(tiny_config, out=out)
    before = folder_files(out)
    # Python's own SIGINT handler, whatever this process inherited: a shell without job control
    # starts a background job with SIGINT ignored, and Python then installs none.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            capwatch.run_experiment(tiny_config, {"pairs.count": 200000}, out=out)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert time.monotonic() - start < 10.0
    assert folder_files(out) == before
    assert not [p for p in os.listdir(tmp_path) if p.startswith("res.")]  # no temporary folder
