"""PPO studies (resumable, compact, with provenance) and the SB3 bench's contract."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gmrl_lite import ppo_studies
from gmrl_lite.studies import cartpole


def test_cartpole_study_is_resumable_and_compact(tmp_path, capsys):
    out, runs = tmp_path / "data", tmp_path / "runs"
    argv = ["--budget", "ci", "--out", str(out), "--runs-dir", str(runs)]
    argv += ["--methods", "wogm,am-wgm"]
    assert cartpole.main(argv) == 0
    assert "0 of 2 runs done, 2 to run" in capsys.readouterr().out
    names = {p.name for p in out.iterdir()}
    assert {
        "PROVENANCE.json",
        "summary.csv",
        "curves.csv",
        "evals.csv",
        "table.csv",
    } <= names
    prov = json.loads((out / "PROVENANCE.json").read_text())
    assert prov["command"].startswith("python -m gmrl_lite study cartpole")
    assert prov["budget"] == "ci" and prov["runs_done"] == 2
    assert prov["package_version"] and "date" in prov and "git_commit" in prov
    table = ppo_studies.read_csv(out / "table.csv")
    assert {r["method"] for r in table} == {"wogm", "am-wgm"}
    assert all(r["n"] == 1 for r in table)
    # nothing is pickled; the run JSONs stay small
    assert all(p.suffix == ".json" for p in (out / "runs").iterdir())
    assert sum(p.stat().st_size for p in out.rglob("*")) < 200_000
    before = (out / "runs" / "CartPole-v1__wogm__s1.json").read_text()
    assert cartpole.main(argv) == 0  # resumes: nothing left to run
    assert "2 of 2 runs done, 0 to run" in capsys.readouterr().out
    assert (out / "runs" / "CartPole-v1__wogm__s1.json").read_text() == before


def test_the_tables_are_the_record_and_one_folder_holds_one_budget(tmp_path, capsys):
    """A fresh clone holds a study's tables without its run files: rerunning
    runs nothing and keeps every row; growing it runs only the new seeds;
    another budget into the same folder is refused and changes nothing."""
    import shutil

    out, runs = tmp_path / "data", tmp_path / "runs"
    argv = ["--budget", "ci", "--out", str(out), "--runs-dir", str(runs)]
    argv += ["--methods", "wogm"]
    assert cartpole.main(argv) == 0
    tables = {
        n: ppo_studies.read_csv(out / f"{n}.csv")
        for n in ("summary", "curves", "evals")
    }
    shutil.rmtree(out / "runs")
    capsys.readouterr()
    assert cartpole.main(argv) == 0
    assert "1 of 1 runs done, 0 to run" in capsys.readouterr().out
    assert {n: ppo_studies.read_csv(out / f"{n}.csv") for n in tables} == tables
    assert json.loads((out / "PROVENANCE.json").read_text())["runs_done"] == 1
    assert cartpole.main([*argv, "--seeds", "2"]) == 0
    assert "1 of 2 runs done, 1 to run" in capsys.readouterr().out
    summary = ppo_studies.read_csv(out / "summary.csv")
    assert sorted(r["seed"] for r in summary) == [1, 2]
    assert [r for r in summary if r["seed"] == 1] == tables["summary"]
    curves = ppo_studies.read_csv(out / "curves.csv")
    assert [r for r in curves if r["seed"] == 1] == tables["curves"]
    stored = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert cartpole.main(["--budget", "full", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "holds the ['ci'] budget" in err and f"--out {out}-full" in err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == stored
    assert cartpole.main([*argv, "--steps", "4096"]) == 2  # another budget per run
    assert "holds the ['ci'] budget" in capsys.readouterr().err


def test_a_study_on_two_workers_equals_one_on_one(tmp_path, capsys):
    """Workers only compute: the files and tables match the one-process run
    (wall times aside)."""
    timing = {"train_seconds", "sps"}

    def study(workers: int) -> tuple[list[dict], list[dict]]:
        out = tmp_path / f"w{workers}"
        argv = ["--budget", "ci", "--out", str(out), "--runs-dir", str(out / "r")]
        assert cartpole.main([*argv, "--workers", str(workers)]) == 0
        summary = [
            {k: v for k, v in r.items() if k not in timing}
            for r in ppo_studies.read_csv(out / "summary.csv")
        ]
        assert len(summary) == 3  # three methods, one seed
        return summary, ppo_studies.read_csv(out / "curves.csv")

    assert study(2) == study(1)
    log = capsys.readouterr().out
    assert log.count("[3/3] CartPole-v1") == 2  # each study logged its last run
    assert cartpole.main(["--budget", "ci", "--workers", "0"]) == 2
    assert "--workers must be >= 1, got 0" in capsys.readouterr().err


def test_study_rejects_bad_arguments(tmp_path, capsys):
    assert cartpole.main(["--budget", "huge", "--out", str(tmp_path / "x")]) == 2
    assert "--budget must be one of" in capsys.readouterr().err
    assert cartpole.main(["--methods", "sgd", "--out", str(tmp_path / "x")]) == 2
    assert "--methods must be among" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_statistics():
    x = [1.0, 2.0, 3.0, 4.0, 100.0, 5.0, 6.0, 7.0]
    assert ppo_studies.iqm(x) == pytest.approx(np.mean([3, 4, 5, 6]))
    lo, hi = ppo_studies.bootstrap_ci(x)
    assert lo <= ppo_studies.iqm(x) <= hi
    rows = [
        {"env_id": "E", "method": m, "seed": s, "max_avg_return": v + s}
        for m, v in (("wogm", 0.0), ("m-wgm", 100.0), ("am-wgm", 0.0))
        for s in range(5)
    ]
    v = {r["method"]: r["verdict"] for r in ppo_studies.verdicts(rows)}
    assert v == {"m-wgm": "supported", "am-wgm": "inconclusive"}
    change = ppo_studies.percent_change(rows)
    assert change["E"]["m-wgm"] == pytest.approx(5000.0)
    paper = ppo_studies.paper_percent_change()
    assert paper["HalfCheetah-v5"]["am-wgm"] == pytest.approx(100 * 437 / 3600)


def test_gif_of_frames():
    frames = [np.full((8, 8, 3), i * 40, np.uint8) for i in range(4)]
    gif = ppo_studies.frames_to_gif(frames)
    assert gif[:6] in (b"GIF87a", b"GIF89a")


def test_bench_ppo_quick_prints_the_ratio_last(capsys):
    pytest.importorskip("stable_baselines3")
    from gmrl_lite.bench import ppo as bench

    code = bench.main(["--quick", "--sets", "cartpole", "--seeds", "1"])
    assert code == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1].startswith("ppo_sps_vs_sb3=")
    assert float(lines[-1].split("=")[1]) > 0
    assert any("gm_overhead" in line for line in lines)


def test_bench_sb3_kwargs_mirror_the_config():
    pytest.importorskip("stable_baselines3")
    from gmrl_lite import ppo
    from gmrl_lite.bench.ppo import sb3_kwargs

    cfg = ppo.make_config(env_id="CartPole-v1", preset="sb3-cartpole")
    kw = sb3_kwargs(cfg)
    assert (kw["n_steps"], kw["batch_size"], kw["n_epochs"]) == (32, 256, 20)
    assert (kw["gamma"], kw["gae_lambda"], kw["clip_range_vf"]) == (0.98, 0.8, None)
    assert kw["learning_rate"](0.5) == pytest.approx(5e-4)  # lin_1e-3
    assert kw["clip_range"](0.5) == pytest.approx(0.1)  # lin_0.2
    assert kw["policy_kwargs"]["net_arch"] == {"pi": [64, 64], "vf": [64, 64]}


def test_a_folder_grown_by_several_commands_keeps_each_in_its_provenance(
    tmp_path, capsys
):
    """Commands that add methods or seeds to one folder are each kept in
    `sessions` (one entry per command, however many runs it made); the top
    level describes every run the folder holds; a field an earlier writer
    added (a note) is kept."""
    out, runs = tmp_path / "data", tmp_path / "runs"
    argv = ["--budget", "ci", "--out", str(out), "--runs-dir", str(runs)]
    assert cartpole.main([*argv, "--methods", "wogm", "--seeds", "2"]) == 0
    path = out / "PROVENANCE.json"
    prov = json.loads(path.read_text())
    assert [s["runs_done"] for s in prov["sessions"]] == [2]  # one command
    assert prov["runs_done"] == 2 and prov["runs_planned"] == 2
    path.write_text(json.dumps({**prov, "note": "kept"}))
    assert cartpole.main([*argv, "--methods", "am-wgm"]) == 0
    prov = json.loads(path.read_text())
    first, second = prov["sessions"]
    assert "--methods wogm" in first["command"] and first["seeds"] == [1, 2]
    assert "--methods am-wgm" in second["command"] and second["methods"] == ["am-wgm"]
    assert prov["command"] == second["command"] and prov["date"] == second["date"]
    assert (first["runs_planned"], second["runs_planned"]) == (2, 1)
    assert prov["note"] == "kept"
    assert prov["methods_per_env"] == {"CartPole-v1": ["wogm", "am-wgm"]}
    assert prov["methods"] == ["wogm", "am-wgm"] and prov["seeds"] == [1, 2]
    assert prov["runs_done"] == 3 and prov["runs_planned"] == 3
    assert len(ppo_studies.read_csv(out / "summary.csv")) == 3
    capsys.readouterr()
    assert cartpole.main([*argv, "--methods", "am-wgm"]) == 0  # nothing to run
    assert "1 of 1 runs done, 0 to run" in capsys.readouterr().out
    assert json.loads(path.read_text()) == prov  # and nothing rewritten
