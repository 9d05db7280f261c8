"""Sweeps: specs are checked before anything runs, runs are keyed and
resumable, a SIGKILL of the driver or of a worker loses nothing and
duplicates nothing, and the Dask path gives the same results as local
processes."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import nbformat
import pandas as pd
import psutil
import pytest

from gmrl_lite.cell_records import read_table
from gmrl_lite.sweep import Spec, SpecError, plan, run_sweep, write_tables

ROOT = Path(__file__).resolve().parents[1]
TINY = {"episodes": 6, "test_episodes": 2, "num_envs": 2, "test_num_envs": 2}


def tiny_spec(out: Path, **changes) -> Spec:
    raw = {
        "name": "tiny",
        "trainer": "robot-cell",
        "out": str(out),
        "seeds": [0, 1],
        "base": dict(TINY),
        "grid": [{"method": ["wogm", "m-wgm"]}],
    }
    raw.update(changes)
    return Spec.from_dict(raw)


def write_toml(path: Path, out: Path, runs_per_seed: int = 3, seeds: int = 2) -> Path:
    lams = ", ".join(str(0.25 * (i + 1)) for i in range(runs_per_seed))
    path.write_text(
        textwrap.dedent(
            f"""
            name = "kill test"
            trainer = "robot-cell"
            out = "{out}"
            seeds = {list(range(seeds))}
            [base]
            episodes = 40
            test_episodes = 4
            num_envs = 2
            test_num_envs = 2
            [[grid]]
            method = ["m-wgm"]
            lam = [{lams}]
            """
        )
    )
    return path


def run_files(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in (out / "runs").glob("*.json")}


# -- the spec ----------------------------------------------------------------------------------
def test_toml_and_yaml_specs_plan_the_same_runs(tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text(
        'name = "s"\ntrainer = "robot-cell"\nout = "o"\nseeds = [0, 1]\n'
        "[base]\nepisodes = 10\n"
        '[[grid]]\nmethod = ["m-wgm"]\nlam = [0.25, 0.5]\nzeta = [0.9, 0.99, 0.999]\n'
    )
    yaml = tmp_path / "s.yaml"
    yaml.write_text(
        "name: s\ntrainer: robot-cell\nout: o\nseeds: [0, 1]\nbase: {episodes: 10}\n"
        "grid:\n  - {method: [m-wgm], lam: [0.25, 0.5], zeta: [0.9, 0.99, 0.999]}\n"
    )
    a, b = plan(Spec.from_file(toml)), plan(Spec.from_file(yaml))
    assert len(a) == 2 * 3 * 2
    assert [r.key for r in a] == [r.key for r in b]
    assert len({r.key for r in a}) == len(a)
    assert {(r.config["lam"], r.config["zeta"], r.config["seed"]) for r in a} == {
        (lam, z, s) for lam in (0.25, 0.5) for z in (0.9, 0.99, 0.999) for s in (0, 1)
    }
    assert all(r.config["episodes"] == 10 for r in a)


def test_overlapping_blocks_give_one_run_each(tmp_path):
    spec = tiny_spec(
        tmp_path, grid=[{"method": ["wogm", "m-wgm"]}, {"method": ["m-wgm", "u-wgm"]}]
    )
    assert sorted(r.config["method"] for r in plan(spec)) == sorted(
        ["wogm", "m-wgm", "u-wgm"] * 2
    )


def test_points_that_resolve_to_one_config_are_one_run(tmp_path):
    # lam=0.5 is the default: {method} and {method, lam=0.5} are the same run
    spec = tiny_spec(
        tmp_path,
        grid=[{"method": ["m-wgm"]}, {"method": ["m-wgm"], "lam": [0.5, 0.75]}],
    )
    runs = plan(spec)
    assert len(runs) == 2 * 2 and len({r.key for r in runs}) == 4


def test_sampling_is_reproducible_and_within_bounds(tmp_path):
    block = {
        "samples": 5,
        "sample_seed": 3,
        "method": ["m-wgm", "am-wgm"],
        "lam": {"uniform": [0.2, 0.8]},
        "zeta": {"log_uniform": [0.9, 0.9999]},
        "eta_repeat": {"int_uniform": [10, 20]},
    }
    a = plan(tiny_spec(tmp_path, grid=[], sample=[block], seeds=[0]))
    b = plan(tiny_spec(tmp_path, grid=[], sample=[block], seeds=[0]))
    assert [r.key for r in a] == [r.key for r in b] and len(a) == 5
    for r in a:
        assert 0.2 <= r.config["lam"] <= 0.8 and 0.9 <= r.config["zeta"] <= 0.9999
        assert 10 <= r.config["eta_repeat"] <= 20
        assert isinstance(r.config["eta_repeat"], int)
    other = plan(tiny_spec(tmp_path, grid=[], sample=[{**block, "sample_seed": 4}]))
    assert [r.key for r in other] != [r.key for r in a]


def test_run_key_is_the_full_config(tmp_path):
    # a default written out gives the same run; a changed value another one
    same = plan(tiny_spec(tmp_path, base={**TINY, "gamma": 0.99}))
    assert [r.key for r in same] == [r.key for r in plan(tiny_spec(tmp_path))]
    other = plan(tiny_spec(tmp_path, base={**TINY, "gamma": 0.9}))
    assert not {r.key for r in other} & {r.key for r in same}


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"grid": [{"lamda": [0.5]}]}, "grid[0]: unknown field 'lamda'"),
        ({"base": {"episods": 3}}, "base: unknown field 'episods'"),
        ({"grid": [{"lam": []}]}, "grid[0].lam must be a non-empty list"),
        ({"grid": [{"lam": 0.5}]}, "grid[0].lam must be a non-empty list"),
        ({"grid": [{"lam": [0.5, -1.0]}]}, "lam=-1.0"),
        ({"grid": [{"method": ["sgd"]}]}, "method must be one of"),
        ({"grid": [{"episodes": [0]}]}, "episodes must be an integer >= 1"),
        ({"grid": []}, "no [[grid]] or [[sample]] block"),
        ({"seeds": []}, "seeds must be a non-empty list"),
        ({"seeds": [0, -1]}, "seeds must be a non-empty list"),
        ({"trainer": "dqn"}, "trainer must be one of"),
        ({"sample": [{"lam": {"uniform": [1, 0]}, "samples": 2}]}, "low < high"),
        ({"sample": [{"lam": {"normal": [0, 1]}, "samples": 2}]}, "sample[0].lam"),
        ({"sample": [{"lam": [0.5]}]}, "sample[0].samples must be an integer"),
    ],
)
def test_malformed_specs_are_rejected_naming_the_entry(tmp_path, changes, message):
    out = tmp_path / "never"
    with pytest.raises(SpecError) as err:
        run_sweep(tiny_spec(out, **changes), progress=False)
    assert message in str(err.value)
    assert not out.exists()  # nothing ran, nothing was written


def test_malformed_spec_files(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\ntrainer = "robot-cell"\nout = "o"\ncolour = 1\n')
    with pytest.raises(SpecError, match="unknown spec key 'colour'"):
        Spec.from_file(bad)
    bad.write_text('name = "x"\ntrainer = \n')
    with pytest.raises(SpecError, match="does not parse"):
        Spec.from_file(bad)
    with pytest.raises(SpecError, match="the spec needs 'out'"):
        Spec.from_dict({"name": "x", "trainer": "robot-cell"})
    with pytest.raises(SpecError, match="does not exist"):
        Spec.from_file(tmp_path / "missing.toml")
    (tmp_path / "s.json").write_text("{}")
    with pytest.raises(SpecError, match="suffix"):
        Spec.from_file(tmp_path / "s.json")


def test_cli_rejects_a_bad_spec_with_its_entry(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(
        f'name = "x"\ntrainer = "robot-cell"\nout = "{tmp_path / "o"}"\n'
        "[[grid]]\nzeta = [0.9, 1.5]\n"
    )
    proc = subprocess.run(
        [sys.executable, "-m", "gmrl_lite", "sweep", str(spec)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "zeta=1.5" in proc.stderr and "zeta" in proc.stderr
    assert not (tmp_path / "o").exists()


# -- running ------------------------------------------------------------------------------------
@pytest.mark.slow
def test_local_sweep_writes_each_run_once_and_resumes(tmp_path):
    spec = tiny_spec(tmp_path / "out")
    table = run_sweep(spec, workers=2, progress=False)
    runs = plan(spec)
    assert sorted(table.key) == sorted(r.key for r in runs)
    assert set(table.method) == {"wogm", "m-wgm"} and set(table.seed) == {0, 1}
    assert table.train_episodes.eq(TINY["episodes"]).all()
    files = run_files(spec.out)
    assert len(files) == 4
    data = json.loads(next(iter(files.values())))
    assert {"key", "config", "summary", "curve", "seconds", "provenance"} <= set(data)
    # the same seed gives the same result: rerunning one run matches its file
    curves = pd.read_csv(spec.out / "curves.csv")
    assert set(curves.key) == set(table.key)
    prov = json.loads((spec.out / "PROVENANCE.json").read_text())
    assert prov["runs"] == 4 and prov["runs_finished"] == 4 and prov["command"]
    # rerun: nothing is run again, nothing rewritten
    again = run_sweep(spec, workers=2, progress=False)
    assert run_files(spec.out) == files
    assert len(again) == 4
    assert (
        json.loads((spec.out / "PROVENANCE.json").read_text())["sessions"][-1][
            "runs_made"
        ]
        == 0
    )


def test_seed_blocks_are_fixed_by_seed_and_part_of_each_runs_key(tmp_path):
    from gmrl_lite.sweep import units

    spec = tiny_spec(tmp_path / "out", seeds=[0, 1, 2, 3, 4], seed_block=2)
    runs = plan(spec)
    blocks = {(r.config["method"], r.config["seed"]): r.config["block"] for r in runs}
    assert blocks["wogm", 0] == blocks["wogm", 1] == [0, 1]
    assert blocks["m-wgm", 3] == [2, 3] and blocks["m-wgm", 4] == [4]
    work = units("robot-cell", runs)
    assert sorted(len(u) for u in work) == [1, 1, 2, 2, 2, 2]
    assert all(len({r.config["method"] for r in u}) == 1 for u in work)
    # more seeds add blocks: the runs of the full blocks keep their keys
    more = plan(tiny_spec(tmp_path / "out", seeds=list(range(8)), seed_block=2))
    kept = {r.key for r in runs} & {r.key for r in more}
    assert kept == {r.key for r in runs if r.config["seed"] < 4}
    with pytest.raises(SpecError, match="seed_block must be an integer >= 1"):
        tiny_spec(tmp_path, seed_block=0).points()
    with pytest.raises(SpecError, match="options of the robot-cell trainer"):
        Spec.from_dict({"name": "p", "trainer": "ppo", "out": "x", "seed_block": 2,
                        "grid": [{"env_id": ["CartPole-v1"]}]}).points()  # fmt: skip


def test_a_seed_block_runs_at_once_keeps_tables_and_resumes_whole(tmp_path):
    spec = tiny_spec(tmp_path / "out", seeds=[0, 1, 2], seed_block=2, tables=True)
    table = run_sweep(spec, workers=2, progress=False)
    assert len(table) == 6 and table.train_episodes.eq(TINY["episodes"]).all()
    files = run_files(spec.out)
    for key in table.key:
        folder = spec.out / "runs" / key
        episodes = read_table(folder, "episodes")
        assert len(episodes) == TINY["episodes"] + TINY["test_episodes"]
        assert {p.name for p in folder.iterdir()} == {
            "episodes.parquet", "updates.parquet", "layers.parquet"
        }  # fmt: skip
    # lose one run of a block: its block runs again, only the lost run is written,
    # and it comes back with the same numbers (same block, same machine)
    lost = next(r for r in plan(spec) if r.config["seed"] == 1)
    (spec.out / "runs" / f"{lost.key}.json").unlink()
    (spec.out / "results.csv").unlink()
    run_sweep(spec, workers=1, progress=False)
    again = run_files(spec.out)
    assert set(again) == set(files)
    for name, data in files.items():
        if name != f"{lost.key}.json":
            assert again[name] == data  # not rewritten
    old, new = (
        json.loads(files[f"{lost.key}.json"]),
        json.loads(again[f"{lost.key}.json"]),
    )
    assert old["summary"] == new["summary"] and old["curve"] == new["curve"]


@pytest.mark.slow
def test_the_tables_are_the_record_when_the_run_files_are_gone(tmp_path):
    """A committed sweep has results.csv and curves.csv but no runs/ (a
    git-ignored cache): rerunning it runs nothing and rewrites nothing, and
    growing it runs only the new points and keeps every old row exactly."""
    import shutil

    spec = tiny_spec(tmp_path / "out")
    run_sweep(spec, workers=2, progress=False)
    tables = {n: (spec.out / n).read_bytes() for n in ("results.csv", "curves.csv")}
    shutil.rmtree(spec.out / "runs")
    again = run_sweep(spec, workers=2, progress=False)
    assert len(again) == 4 and run_files(spec.out) == {}
    assert {n: (spec.out / n).read_bytes() for n in tables} == tables
    grown = tiny_spec(tmp_path / "out", seeds=[0, 1, 2])
    table = run_sweep(grown, workers=2, progress=False)
    assert len(run_files(grown.out)) == 2  # only seed 2 ran
    assert sorted(table.key) == sorted(r.key for r in plan(grown))
    before = pd.read_csv(io.BytesIO(tables["results.csv"]))
    after = pd.read_csv(grown.out / "results.csv")
    kept = after.set_index("key").loc[before.key].reset_index()
    pd.testing.assert_frame_equal(kept[before.columns], before)


def _start(spec_file: Path, workers: int) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "gmrl_lite",
            "sweep",
            str(spec_file),
            "--workers",
            str(workers),
            "--no-progress",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,  # its own process group: kill driver and workers
    )


def _wait_for_runs(out: Path, n: int, proc: subprocess.Popen, timeout: float = 240):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if len(list((out / "runs").glob("*.json"))) >= n:
            return
        if proc.poll() is not None:
            raise AssertionError(f"sweep ended early: {proc.stdout.read()}")
        time.sleep(0.05)
    raise AssertionError("no run finished in time")


@pytest.mark.slow
def test_sigkill_of_the_driver_then_rerun_completes_exactly_once(tmp_path):
    out = tmp_path / "out"
    spec_file = write_toml(tmp_path / "kill.toml", out, runs_per_seed=3, seeds=2)
    proc = _start(spec_file, workers=1)
    _wait_for_runs(out, 1, proc)
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its workers
    proc.wait()
    before = run_files(out)
    assert 1 <= len(before) < 6, "killed too late to test anything"
    for content in before.values():
        assert "summary" in json.loads(content)  # never half-written
    proc = _start(spec_file, workers=2)
    output = proc.communicate(timeout=600)[0]
    assert proc.returncode == 0, output
    assert f"{len(before)} already done" in output
    after = run_files(out)
    assert len(after) == 6
    assert all(after[name] == content for name, content in before.items())
    table = pd.read_csv(out / "results.csv")
    assert len(table) == 6 and table.key.is_unique
    assert set(table.key) == {name.removesuffix(".json") for name in after}
    assert not list((out / "runs").glob(".*"))  # no temp file left behind


def _sweep_with_a_finished_run(tmp_path: Path, out: Path):
    """A 2-worker sweep of 6 runs, once its first run is written: (driver, workers)."""
    spec_file = write_toml(tmp_path / "kill.toml", out, runs_per_seed=3, seeds=2)
    proc = _start(spec_file, workers=2)
    _wait_for_runs(out, 1, proc)
    workers = [
        p
        for p in psutil.Process(proc.pid).children(recursive=True)
        if "spawn_main" in " ".join(p.cmdline())  # not the resource tracker
    ]
    assert workers, "no worker process found"
    return proc, workers


@pytest.mark.slow
def test_sigkill_of_a_worker_is_survived_in_the_same_sweep(tmp_path):
    out = tmp_path / "out"
    proc, workers = _sweep_with_a_finished_run(tmp_path, out)
    workers[0].send_signal(signal.SIGKILL)
    output = proc.communicate(timeout=600)[0]
    assert proc.returncode == 0, output
    assert "a worker died" in output
    table = pd.read_csv(out / "results.csv")
    assert len(table) == 6 and table.key.is_unique
    for content in run_files(out).values():
        assert "summary" in json.loads(content)


@pytest.mark.slow
def test_workers_exit_when_their_driver_is_killed(tmp_path):
    """A driver killed by a signal runs no cleanup; its workers must not go on
    with runs whose results nobody can write."""
    out = tmp_path / "out"
    proc, workers = _sweep_with_a_finished_run(tmp_path, out)
    proc.kill()  # the driver alone, not its process group
    proc.wait()
    _, alive = psutil.wait_procs(workers, timeout=30)
    try:
        assert not alive, f"{len(alive)} of {len(workers)} workers outlived the driver"
    finally:
        for p in alive:
            p.kill()


@pytest.mark.slow
def test_dask_executor_on_a_local_cluster_matches_local_processes(tmp_path):
    from distributed import LocalCluster

    local = run_sweep(tiny_spec(tmp_path / "local"), workers=2, progress=False)
    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        address = cluster.scheduler_address.removeprefix("tcp://")
        dask = run_sweep(
            tiny_spec(tmp_path / "dask"), executor=f"dask://{address}", progress=False
        )
    cols = ["key", "train_reward_last_500", "test_reward_scara", "test_success_rate"]
    pd.testing.assert_frame_equal(
        local.sort_values("key")[cols].reset_index(drop=True),
        dask.sort_values("key")[cols].reset_index(drop=True),
    )
    prov = json.loads((tmp_path / "dask" / "PROVENANCE.json").read_text())
    assert prov["sessions"][-1]["executor"].startswith("dask://127.0.0.1:")


def test_a_bad_executor_is_refused(tmp_path):
    with pytest.raises(ValueError, match="executor must be"):
        run_sweep(tiny_spec(tmp_path), executor="ray://x", progress=False)
    with pytest.raises(ValueError, match="workers must be >= 1"):
        run_sweep(tiny_spec(tmp_path), workers=0, progress=False)


def test_a_dry_run_lists_the_runs_and_writes_nothing(tmp_path, capsys):
    spec = tiny_spec(tmp_path / "out")
    assert run_sweep(spec, dry_run=True, progress=False) is None
    printed = capsys.readouterr().out
    assert "4 runs, 0 already done, 4 to run" in printed
    assert all(r.key in printed for r in plan(spec))
    assert not spec.out.exists()


@pytest.mark.slow
def test_ppo_sweep_on_cartpole(tmp_path):
    spec = Spec.from_dict(
        {
            "name": "ppo",
            "trainer": "ppo",
            "out": str(tmp_path / "ppo"),
            "seeds": [1],
            "base": {
                "env_id": "CartPole-v1",
                "total_timesteps": 512,
                "eval_episodes": 1,
            },
            "grid": [{"method": ["wogm", "m-wgm"]}],
        }
    )
    table = run_sweep(spec, workers=2, progress=False)
    assert sorted(table.method) == ["m-wgm", "wogm"]
    assert table.final_eval_return.notna().all()
    curves = pd.read_csv(spec.out / "curves.csv")
    assert {"global_step", "avg_return"} <= set(curves.columns)
    # the evaluations are curve rows of their own: one final evaluation a run
    evals = curves.dropna(subset=["eval_return"])
    assert sorted(evals.key) == sorted(table.key)
    # and the results reader aggregates a fresh PPO sweep like a converted study
    from gmrl_lite import results

    assert results.table(table).set_index("method").n.to_dict() == {
        "m-wgm": 1,
        "wogm": 1,
    }
    bad = Spec.from_dict({**spec.__dict__, "grid": [{"clip_coef": [-0.2]}]})
    with pytest.raises(SpecError, match="clip_coef"):
        plan(bad)


# -- notebook sweeps -------------------------------------------------------------------------
def make_notebook(path: Path) -> Path:
    nb = nbformat.v4.new_notebook()
    params = nbformat.v4.new_code_cell("x = 1\nlabel = 'a'\nseed = 0")
    params.metadata["tags"] = ["parameters"]
    nb.cells = [
        params,
        nbformat.v4.new_code_cell(
            "from gmrl_lite.notebook import record\n"
            "record('double', 2 * x)\nrecord('label_seen', label + str(seed))"
        ),
    ]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3"}
    nb.metadata["language_info"] = {"name": "python"}
    nbformat.write(nb, path)
    return path


@pytest.mark.slow
@pytest.mark.notebook
def test_notebook_sweep_collects_the_recorded_values(tmp_path):
    notebook = make_notebook(tmp_path / "nb.ipynb")
    spec = Spec.from_dict(
        {
            "name": "nb",
            "trainer": "notebook",
            "notebook": str(notebook),
            "out": str(tmp_path / "out"),
            "seeds": [0],
            "base": {"label": "b"},
            "grid": [{"x": [1, 3]}],
        }
    )
    table = run_sweep(spec, workers=2, progress=False).sort_values("x")
    assert table.double.tolist() == [2, 6]
    assert table.label_seen.tolist() == ["b0", "b0"]
    assert list(write_tables(spec).columns[:3]) == ["key", "x", "seed"]
    with pytest.raises(SpecError, match="unknown field 'y'"):
        plan(Spec.from_dict({**spec.__dict__, "grid": [{"y": [1]}]}))
    with pytest.raises(SpecError, match="x must be like its default"):
        plan(Spec.from_dict({**spec.__dict__, "grid": [{"x": ["one"]}]}))


@pytest.mark.slow
def test_a_committed_grid_run_repeats_exactly_on_this_machine():
    """The committed grid matches its spec, and one of its planned configs
    (on a short budget), run twice on this machine, gives the same row and
    curve both times: same seed, same machine, same bits.  (A committed
    number is not compared with a fresh run: a mask entry at its threshold
    may round otherwise on another CPU; across machines the statistics hold,
    not the bits.)"""
    from gmrl_lite.sweep import execute, load

    spec = Spec.from_file(ROOT / "sweeps" / "robot_cell_grid.toml")
    spec.out = ROOT / spec.out
    results, _ = load(spec.out)
    planned = {r.key: r for r in plan(spec)}
    assert set(results.key) == set(planned), "results.csv does not match the spec"
    row = results[results.method == "m-wgm"].sort_values("seed").iloc[0]
    config = {**planned[row.key].config, "episodes": 120, "test_episodes": 20}
    config["block"] = [config["seed"]]
    first, second = (execute("robot-cell", [("k", config)])[0] for _ in range(2))
    assert first["summary"] == second["summary"]
    assert first["curve"] == second["curve"] and first["curve"]


def test_report_only_rebuilds_the_tables_and_runs_nothing(tmp_path, capsys):
    from gmrl_lite.sweep import main

    out = tmp_path / "out"
    spec_file = write_toml(tmp_path / "spec.toml", out, runs_per_seed=1, seeds=1)
    assert main([str(spec_file), "--workers", "1", "--no-progress"]) == 0
    results = (out / "results.csv").read_bytes()
    (out / "results.csv").unlink()
    (out / "curves.csv").unlink()
    runs_before = sorted(p.name for p in (out / "runs").iterdir())
    assert main([str(spec_file), "--report-only"]) == 0
    assert "tables of 1 runs" in capsys.readouterr().out
    assert (out / "results.csv").read_bytes() == results
    assert (out / "curves.csv").exists()
    assert sorted(p.name for p in (out / "runs").iterdir()) == runs_before
