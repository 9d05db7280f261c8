"""Hyperparameter sweeps: `python -m gmrl_lite sweep SPEC [--workers N] [--dry-run]
[--report-only]`.

A spec (TOML, YAML or `Spec(...)`; examples in sweeps/ and the README) has `name`,
`trainer` (robot-cell, ppo, or notebook with `notebook = "path.ipynb"`, whose
parameters are the fields), `out`, `seeds`, `[base]` fields, and `[[grid]]` blocks
(lists, crossed) or `[[sample]]` blocks (`samples` draws from `sample_seed`: a list
is a choice, else {uniform|log_uniform|int_uniform = [low, high]}).  Robot-cell:
`seed_block = k` trains the seeds of one seed // k as one batched network (part of
each run's config), `tables = true` keeps each run's tables (runs/<key>/).  A run's
key hashes its resolved config.  Workers (local processes, or a Dask scheduler:
--executor dask://host:port) only compute; the driver writes each finished run
atomically as OUT/runs/<key>.json (a rerun after a crash or SIGKILL makes only the
rest) and rebuilds from them OUT/results.csv and OUT/curves.csv, the committed
record, whose rows count as finished.  OUT/PROVENANCE.json names each session.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import multiprocessing
import os
import socket
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm.auto import tqdm

from gmrl_lite.config import provenance, write_json, write_table
from gmrl_lite.sweep_spec import Spec, SpecError, check, is_real, trainer_fields

MAX_RESTARTS = 2  # how often one sweep rebuilds a local pool a dying worker broke


def _tuples(values: dict[str, Any]) -> dict[str, Any]:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}


def _resolve(spec: Spec, point: dict[str, Any]) -> dict[str, Any]:
    """The full, validated config of a run (ValueError on a bad value)."""
    if spec.trainer == "notebook":
        defaults = trainer_fields(spec)
        for name, value in point.items():
            default = defaults[name]
            if type(value) is not type(default) and not (
                is_real(value) and is_real(default)
            ):
                raise ValueError(
                    f"{name} must be like its default {default!r} "
                    f"({type(default).__name__}), got {value!r}"
                )
        return {"notebook": str(spec.notebook), "parameters": {**defaults, **point}}
    if spec.trainer == "ppo":
        from gmrl_lite import ppo

        config = dataclasses.asdict(ppo.make_config(**point))
        return json.loads(json.dumps(config, default=list))
    from gmrl_lite.a2c import A2CConfig  # checks every field, GMAdam's included

    values, size = _tuples(point), spec.seed_block
    seed = values.get("seed", 0)
    block = (s for s in {*spec.seeds, seed} if s // size == seed // size)
    config = A2CConfig(**{**values, "block": tuple(sorted(block))})
    return json.loads(json.dumps(dataclasses.asdict(config)))


def run_key(trainer: str, config: dict[str, Any]) -> str:
    """A short hash of the trainer and full config: the run's file name."""
    text = json.dumps({"trainer": trainer, "config": config}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Run:
    """One planned run: its key, the spec's values (base, block, seed), its config."""

    key: str
    point: dict[str, Any]
    config: dict[str, Any]


def plan(spec: Spec) -> list[Run]:
    """Every run of the spec, validated (SpecError names a bad entry), once."""
    runs: dict[str, Run] = {}
    for point in spec.points():
        try:
            config = _resolve(spec, point)
        except (ValueError, TypeError) as err:
            where = ", ".join(
                f"{k}={v!r}" for k, v in point.items() if k not in spec.base
            )
            raise SpecError(f"bad value in the run {where}: {err}") from err
        key = run_key(spec.trainer, config)
        runs.setdefault(key, Run(key, point, config))
    return list(runs.values())


def units(trainer: str, runs: list[Run]) -> list[list[Run]]:
    """The units of work: a robot-cell setting's seed block together, others alone."""
    if trainer != "robot-cell":
        return [[r] for r in runs]
    groups: dict[str, list[Run]] = {}
    for r in runs:
        setting = {k: v for k, v in r.config.items() if k != "seed"}
        groups.setdefault(json.dumps(setting, sort_keys=True), []).append(r)
    # block by block across the settings: a study cut short stays balanced
    return sorted(groups.values(), key=lambda u: min(r.config["seed"] for r in u))


def execute(
    trainer: str, runs: list[tuple[str, dict[str, Any]]], tables: str | None = None
) -> list[dict[str, Any]]:
    """Run one unit, (key, config) pairs: a run or a robot-cell seed block; per run
    {"summary": flat metrics, "curve": rows, "seconds": the unit's wall time over
    its runs, "host"}; with `tables`, robot-cell runs write TABLES/<key>/*.parquet."""
    import torch

    torch.set_num_threads(1)
    started, config, outs = time.perf_counter(), runs[0][1], []
    if trainer == "robot-cell":
        from gmrl_lite.a2c import A2CConfig, train
        from gmrl_lite.cell_records import round_figures, write_tables

        def binned(table: pd.DataFrame, episode: pd.Series) -> Any:
            return table.assign(episode_bin=(episode - 1) // 50 * 50 + 50).groupby(
                "episode_bin"
            )

        # the curve: per 50 training episodes reward, success rate, task time, λ
        # and Σ|M∘u| (mean and max over the updates), to 6 significant digits
        names = {
            "reward_scara": "reward",
            "success": "success",
            "steps": "steps",
            "lam_scara": "lam",
        }
        results = {
            r.config.seed: r
            for r in train(A2CConfig(**_tuples(config)), progress=False)
        }
        for key, cfg in runs:
            result = results[cfg["seed"]]
            if tables is not None:
                write_tables(result, Path(tables) / key)
            ep, up = result.episodes[result.episodes.phase == "train"], result.updates
            curve = binned(ep, ep.episode)[list(names)].mean().rename(columns=names)
            grads = binned(up, up.episode.clip(lower=1)).update_abs_sum
            curve = curve.join(grads.agg(update_abs_sum="mean", update_abs_max="max"))
            rows = json.loads(curve.reset_index().to_json(orient="records"))
            outs.append((_flat(result.summary), round_figures(rows)))
    elif trainer == "ppo":
        from gmrl_lite import ppo

        values = _tuples({k: v for k, v in config.items() if k != "preset"})
        summary = ppo.run(
            ppo.make_config(preset=config.get("preset", "auto"), **values)
        )
        keep = ("global_step", "avg_return", "episode_return", "lam", "update_abs_sum")
        curve = [{k: r[k] for k in keep if k in r} for r in summary.pop("metrics")]
        # the evaluations as curve rows of their own: global_step, eval_return
        evals = summary.pop("evals", [])
        curve += [{k: e[k] for k in ("global_step", "eval_return")} for e in evals]
        outs = [(_flat(summary), json.loads(json.dumps(curve)))]
    else:
        from gmrl_lite.course import execute as execute_notebook
        from gmrl_lite.notebook import read_records

        path = Path(config["notebook"]).resolve()
        with tempfile.TemporaryDirectory() as tmp:
            execute_notebook(path, Path(tmp) / path.name, config["parameters"])
            outs = [(_flat(read_records(Path(tmp) / path.name)), [])]
    seconds, host = (time.perf_counter() - started) / len(runs), socket.gethostname()
    return [dict(summary=s, curve=c, seconds=seconds, host=host) for s, c in outs]


def _flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}_"))
        elif v is None or isinstance(v, bool | int | float | str):
            out[f"{prefix}{k}"] = v
    return out


def _read_run(out: Path, key: str) -> dict[str, Any] | None:
    """The run's file if it exists and is a complete result, else None."""
    try:
        data = json.loads((out / "runs" / f"{key}.json").read_text())
    except (OSError, ValueError):
        return None
    return data if "summary" in data else None


def load(
    out: str | Path, missing_ok: bool = False
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(results, curves) of a sweep folder (`missing_ok`: empty where none);
    pandas 3 reads floats back exactly, so rewriting them changes nothing."""
    out, frames = Path(out), []
    if not missing_ok and not (out / "results.csv").exists():
        raise FileNotFoundError(f"{out}: no results.csv (run the sweep first)")
    for name in ("results.csv", "curves.csv"):
        try:
            frames.append(pd.read_csv(out / name, dtype={"key": str}))
        except (FileNotFoundError, pd.errors.EmptyDataError):
            frames.append(pd.DataFrame(columns=["key"]))
    return frames[0], frames[1]


def finished_keys(out: Path, runs: list[Run]) -> set[str]:
    """Keys of `runs` with a complete run file or a row in OUT/results.csv."""
    tabled = set(load(out, missing_ok=True)[0]["key"])
    return {r.key for r in runs if r.key in tabled or _read_run(out, r.key)}


def _exit_with_parent(parent: int) -> None:
    """Pool-worker initializer: exit once the driver is gone (a driver killed
    by a signal runs no cleanup, and its workers would go on for hours)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _pool(executor: str, workers: int) -> tuple[Any, Callable[[], Any]]:
    """A concurrent.futures executor (local processes or Dask's) and its close."""
    if executor == "local":
        pool = ProcessPoolExecutor(
            workers,
            multiprocessing.get_context("spawn"),
            initializer=_exit_with_parent,
            initargs=(os.getpid(),),
        )
        return pool, lambda: pool.shutdown(cancel_futures=True)
    from distributed import Client

    client = Client("tcp://" + executor.removeprefix("dask://"), timeout=30)
    return client.get_executor(pure=False, retries=2), client.close


def run_sweep(
    spec: Spec,
    *,
    executor: str = "local",
    workers: int | None = None,
    progress: bool = True,
    command: list[str] | None = None,
    dry_run: bool = False,
) -> pd.DataFrame | None:
    """Run every unfinished run of `spec` on `executor` ("local" or "dask://host:port";
    a pool a dying local worker broke is rebuilt, MAX_RESTARTS times); returns the
    results table.  `dry_run`: check the spec and list the runs, run nothing."""
    check(
        executor == "local" or executor.startswith("dask://"),
        f"executor must be 'local' or 'dask://host:port', got {executor!r}",
    )
    check(workers is None or workers >= 1, f"workers must be >= 1, got {workers}")
    runs, out, workers = plan(spec), spec.out, workers or os.cpu_count() or 1
    done = finished_keys(out, runs)
    todo = [r for r in runs if r.key not in done]
    plural = "s" * (workers != 1)
    where = (
        f"{executor} ({workers} worker{plural})" if executor == "local" else executor
    )
    print(
        f"{spec.name}: {len(runs)} runs, {len(done)} already done, "
        f"{len(todo)} to run on {where}, into {out}"
    )
    if dry_run:
        print(*(f"  {r.key} {r.point}" for r in runs[:20]), sep="\n")
        return None
    for stale in (out / "runs").glob("**/.*.tmp"):  # a driver killed mid-write
        stale.unlink(missing_ok=True)
    started, prov = time.perf_counter(), provenance(command)
    _write_provenance(spec, runs, prov)  # the folder says at once what makes it
    bar = tqdm(total=len(todo), disable=not progress, unit="run", desc=spec.name)
    tables = str(out / "runs") if spec.tables else None
    made = 0
    try:
        for attempt in range(MAX_RESTARTS + 1 if todo else 0):
            pending = {r.key for r in todo}
            work = [
                u for u in units(spec.trainer, runs) if pending & {r.key for r in u}
            ]
            pool, close = _pool(executor, workers)
            try:
                futures = {
                    pool.submit(
                        execute, spec.trainer, [(r.key, r.config) for r in u], tables
                    ): u
                    for u in work
                }
                for future in as_completed(futures):
                    for run, result in zip(
                        futures[future], future.result(), strict=True
                    ):
                        if run.key not in pending:
                            continue  # finished before, in an earlier session
                        record = {
                            "key": run.key,
                            "trainer": spec.trainer,
                            "point": run.point,
                            "config": run.config,
                            **result,
                            "provenance": prov,
                        }
                        rows = "curve" if spec.trainer == "robot-cell" else None
                        write_json(out / "runs" / f"{run.key}.json", record, rows=rows)
                        made += 1
                        bar.update(1)
                break
            except BrokenProcessPool as err:
                if attempt == MAX_RESTARTS:
                    raise
                todo = [r for r in todo if not _read_run(out, r.key)]
                print(
                    f"a worker died ({err}); restarting the pool for {len(todo)} runs"
                )
            finally:
                close()
    finally:
        bar.close()
        table = write_tables(spec, runs)
        seconds = round(time.perf_counter() - started, 1)
        session = dict(
            runs_made=made,
            executor=executor,
            seconds=seconds,
            workers=workers if executor == "local" else None,
        )
        _write_provenance(spec, runs, prov, session)
    return table


def write_tables(spec: Spec, runs: list[Run] | None = None) -> pd.DataFrame:
    """Rebuild OUT/results.csv and OUT/curves.csv, in plan order, from the
    finished run files (a planned run with no file keeps its existing rows),
    and PROVENANCE.json's count of finished runs."""
    runs = plan(spec) if runs is None else runs
    old_rows, old_curves = load(spec.out, missing_ok=True)
    old_rows = old_rows.set_index(old_rows["key"], drop=False)
    old_curves = dict(list(old_curves.groupby("key", sort=False)))
    names = [
        k
        for b in [*spec.grid, *spec.sample]
        for k in b
        if k not in ("samples", "sample_seed")
    ]
    columns = list(dict.fromkeys([*names, "seed"]))  # the swept fields, then seed
    rows, curves = [], []
    for run in runs:
        if (data := _read_run(spec.out, run.key)) is None:
            if run.key in old_rows.index:
                rows.append(old_rows.loc[run.key].to_dict())
                curves += old_curves.get(run.key, pd.DataFrame()).to_dict("records")
            continue
        config = run.config["parameters"] if spec.trainer == "notebook" else run.config
        point = {n: config.get(n, run.point.get(n)) for n in columns}
        point = {
            k: json.dumps(v) if isinstance(v, list) else v for k, v in point.items()
        }
        # set_fields: which swept fields this run's block set (the others: defaults)
        set_fields = json.dumps(sorted(set(run.point) & set(columns)))
        rows.append(
            {
                "key": run.key,
                **point,
                **data["summary"],
                "seconds": data["seconds"],
                "set_fields": set_fields,
            }
        )
        curves += [{"key": run.key, **row} for row in data["curve"]]
    table = pd.DataFrame(rows)
    write_table(spec.out / "results.csv", table)
    write_table(spec.out / "curves.csv", pd.DataFrame(curves))
    if (path := spec.out / "PROVENANCE.json").exists():  # say how many the tables hold
        write_json(path, {**json.loads(path.read_text()), "runs_finished": len(table)})
    return table


def _write_provenance(
    spec: Spec,
    runs: list[Run],
    prov: dict[str, Any],
    session: dict[str, Any] | None = None,
) -> None:
    """OUT/PROVENANCE.json: the sweep, the latest command, version, commit, date
    and the finished sessions (`session` appended)."""
    path = spec.out / "PROVENANCE.json"
    sessions = json.loads(path.read_text()).get("sessions", []) if path.exists() else []
    keep = {k: getattr(spec, k) for k in ("trainer", "seeds", "base", "grid", "sample")}
    write_json(
        path,
        {
            "sweep": spec.name,
            "command": prov["command"],
            **keep,
            "runs": len(runs),
            "runs_finished": len(finished_keys(spec.out, runs)),
            "version": prov["gmrl_lite"],
            "commit": prov["git_commit"],
            "date": prov["date"],
            "sessions": [*sessions, *([{**session, **prov}] if session else [])],
        },
    )


def main(argv: list[str] | None = None) -> int:
    """`python -m gmrl_lite sweep SPEC [--executor ...] [--workers N] [--dry-run]
    [--report-only]`; --report-only rebuilds the tables from the finished runs."""
    argv = list(sys.argv[2:] if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog="python -m gmrl_lite sweep", description=__doc__.split("\n")[0]
    )
    parser.add_argument("spec", type=Path, help="the sweep spec (.toml, .yaml or .yml)")
    parser.add_argument("--executor", default="local", help="local or dask://host:port")
    parser.add_argument("--workers", type=int, help="local processes (default: all)")
    parser.add_argument("--dry-run", action="store_true", help="list the runs only")
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="run nothing: rebuild results.csv and curves.csv from the finished runs",
    )
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    try:
        if args.report_only:
            spec = Spec.from_file(args.spec)
            rows = write_tables(spec)
            print(f"{spec.name}: tables of {len(rows)} runs in {spec.out}")
            return 0
        run_sweep(
            Spec.from_file(args.spec),
            executor=args.executor,
            workers=args.workers,
            progress=not args.no_progress,
            dry_run=args.dry_run,
            command=["python", "-m", "gmrl_lite", "sweep", *argv],
        )
    except SpecError as err:
        parser.error(f"{args.spec}: {err}")
    return 0


__all__ = ["Run", "Spec", "SpecError", "execute", "finished_keys", "load", "main"]
__all__ += ["plan", "run_sweep", "units", "write_tables"]
