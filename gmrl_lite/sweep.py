"""Hyperparameter sweeps: `python -m gmrl_lite sweep SPEC.toml`.

A *spec* (TOML or YAML, or `Spec(...)` in Python) names a trainer, a base
config, the seeds, and blocks that grid or sample any config field:

    name = "robot-cell λ×ζ"
    trainer = "robot-cell"            # robot-cell (A2C), ppo, or notebook
    out = "data/sweeps/robot_cell"    # relative to the working directory
    seeds = [0, 1, 2]                 # crossed with every point below
    seed_block = 10                   # robot-cell: seeds k·10 … k·10+9 train as one batch
    tables = true                     # robot-cell: keep each run's tables (runs/<key>/)

    [base]                            # fixed fields of every run
    episodes = 3000

    [[grid]]                          # the cartesian product of the lists
    method = ["m-wgm"]
    lam = [0.25, 0.5, 1.0]
    zeta = [0.9, 0.99, 0.999]

    [[sample]]                        # `samples` random draws
    samples = 8
    sample_seed = 0
    method = ["m-wgm", "am-wgm"]      # a list: a uniform choice
    lam = {uniform = [0.0, 1.0]}      # also log_uniform, int_uniform

With `trainer = "notebook"` and `notebook = "path.ipynb"` the fields are the
notebook's `parameters`; each run executes it with papermill and its
`gmrl_lite.notebook.record` values become the run's results.

Robot-cell runs that differ only in the seed train together, as one batched
network, in fixed blocks of `seed_block` seeds (seed // seed_block names the
block; the spec's seeds in it form it); the block is part of each run's
config and key, so adding seeds adds blocks and keeps the runs made.  A
block is the unit of work: it resumes whole.

Every run is keyed by a hash of its full resolved config.  The driver writes
each finished run atomically as `OUT/runs/<key>.json` (workers only compute
and return), so a run is either complete or absent: a rerun after a crash or
a SIGKILL of the driver or of a worker skips the finished runs and makes
the rest, and every result exists exactly once.  Runs go to local processes
(one torch thread each) or, with `--executor dask://host:port`, to a Dask
distributed scheduler (the workers need not share the file system).
`OUT/results.csv` (one row per run: the swept fields, then the metrics)
and `OUT/curves.csv` (learning curves by key; PPO: also the evaluations, rows
with `eval_return`) are rebuilt from the run
files and are the committed record (`runs/` is a git-ignored cache): a run
already in `results.csv` counts as finished and keeps its row, so rerunning a
committed sweep, or killing that rerun, loses nothing.  `OUT/PROVENANCE.json`
names the command.  A malformed spec is
rejected before anything runs, naming the offending entry.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import hashlib
import itertools
import json
import os
import socket
import sys
import tempfile
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from gmrl_lite.config import write_json, write_table

TRAINERS = ("robot-cell", "ppo", "notebook")
SPEC_KEYS = {
    "name",
    "trainer",
    "out",
    "seeds",
    "seed_block",
    "tables",
    "base",
    "grid",
    "sample",
    "notebook",
}
DISTRIBUTIONS = ("uniform", "log_uniform", "int_uniform")


class SpecError(ValueError):
    """A malformed sweep spec; the message names the offending entry."""


@dataclass
class Spec:
    """What to sweep: see the module docstring for the file format."""

    name: str
    trainer: str
    out: Path
    seeds: list[int] = field(default_factory=lambda: [0])
    base: dict[str, Any] = field(default_factory=dict)
    grid: list[dict[str, list[Any]]] = field(default_factory=list)
    sample: list[dict[str, Any]] = field(default_factory=list)
    notebook: str | None = None
    seed_block: int = 1
    tables: bool = False

    @classmethod
    def from_file(cls, path: str | Path) -> Spec:
        """Read a `.toml`, `.yaml` or `.yml` spec."""
        path = Path(path)
        if not path.is_file():
            raise SpecError(f"spec file {path} does not exist")
        text = path.read_text()
        try:
            if path.suffix == ".toml":
                import tomllib

                raw = tomllib.loads(text)
            elif path.suffix in (".yaml", ".yml"):
                import yaml

                raw = yaml.safe_load(text)
            else:
                raise SpecError(
                    f"spec file {path}: the suffix must be .toml, .yaml or .yml"
                )
        except SpecError:
            raise
        except Exception as err:  # the parsers' own errors name line and column
            raise SpecError(f"spec file {path} does not parse: {err}") from err
        return cls.from_dict(raw)

    @classmethod
    def from_dict(cls, raw: Any) -> Spec:
        """A spec from its parsed file content (checked by `points`)."""
        if not isinstance(raw, dict):
            raise SpecError("a spec must be a table of keys (name, trainer, ...)")
        unknown = sorted(set(raw) - SPEC_KEYS)
        if unknown:
            raise SpecError(
                f"unknown spec key {unknown[0]!r}; allowed: {sorted(SPEC_KEYS)}"
            )
        for key in ("name", "trainer", "out"):
            if key not in raw:
                raise SpecError(f"the spec needs {key!r}")
        grid, sample = raw.get("grid", []), raw.get("sample", [])
        for key, blocks in (("grid", grid), ("sample", sample)):
            if isinstance(blocks, dict):
                raise SpecError(f"{key} must be a list of blocks ([[{key}]] in TOML)")
        return cls(
            name=str(raw["name"]),
            trainer=raw["trainer"],
            out=Path(raw["out"]),
            seeds=raw.get("seeds", [0]),
            base=raw.get("base", {}),
            grid=list(grid),
            sample=list(sample),
            notebook=raw.get("notebook"),
            seed_block=raw.get("seed_block", 1),
            tables=raw.get("tables", False),
        )

    def points(self) -> list[dict[str, Any]]:
        """Every run's overrides (base, block values, seed), checked: raises
        SpecError naming the entry before anything runs."""
        trainer = TRAINER_SPECS.get(self.trainer)
        if trainer is None:
            raise SpecError(
                f"trainer must be one of {list(TRAINERS)}, got {self.trainer!r}"
            )
        fields = trainer.fields(self)
        if not isinstance(self.base, dict):
            raise SpecError("base must be a table of field = value")
        if (
            not isinstance(self.seeds, list)
            or not self.seeds
            or not all(
                isinstance(s, int) and not isinstance(s, bool) and s >= 0
                for s in self.seeds
            )
        ):
            raise SpecError(
                f"seeds must be a non-empty list of integers >= 0, got {self.seeds!r}"
            )
        block = self.seed_block
        if isinstance(block, bool) or not isinstance(block, int) or block < 1:
            raise SpecError(f"seed_block must be an integer >= 1, got {block!r}")
        if (block > 1 or self.tables) and self.trainer != "robot-cell":
            raise SpecError(
                "seed_block and tables are options of the robot-cell trainer"
            )
        if not self.grid and not self.sample:
            raise SpecError(
                "the spec has no [[grid]] or [[sample]] block: nothing to run"
            )
        _check_fields("base", self.base, fields)
        points: list[dict[str, Any]] = []
        for i, block in enumerate(self.grid):
            points += _grid_points(f"grid[{i}]", block, fields)
        for i, block in enumerate(self.sample):
            points += _sample_points(f"sample[{i}]", block, fields)
        runs, seen = [], set()
        for point in points:
            for seed in self.seeds:
                run = {**self.base, **point}
                run.setdefault(trainer.seed_field, seed)
                frozen = json.dumps(run, sort_keys=True)
                if frozen not in seen:  # blocks may overlap: one run each
                    seen.add(frozen)
                    runs.append(run)
        return runs

    def swept_fields(self) -> list[str]:
        """The fields that vary or are set by blocks (the results' first columns)."""
        names: list[str] = []
        for block in [*self.grid, *self.sample]:
            names += [
                k
                for k in block
                if k not in ("samples", "sample_seed") and k not in names
            ]
        seed = TRAINER_SPECS[self.trainer].seed_field
        return [*names, seed] if seed not in names else names


def _check_fields(where: str, values: dict[str, Any], fields: set[str]) -> None:
    for name in values:
        if name not in fields:
            raise SpecError(
                f"{where}: unknown field {name!r}; fields are {sorted(fields)}"
            )


def _grid_points(where: str, block: Any, fields: set[str]) -> list[dict[str, Any]]:
    if not isinstance(block, dict) or not block:
        raise SpecError(f"{where} must be a non-empty table of field = [values]")
    _check_fields(where, block, fields)
    for name, values in block.items():
        if not isinstance(values, list) or not values:
            raise SpecError(
                f"{where}.{name} must be a non-empty list of values, got {values!r}"
            )
    names = list(block)
    return [
        dict(zip(names, combo, strict=True))
        for combo in itertools.product(*block.values())
    ]


def _sample_points(where: str, block: Any, fields: set[str]) -> list[dict[str, Any]]:
    if not isinstance(block, dict):
        raise SpecError(f"{where} must be a table")
    block = dict(block)
    n = block.pop("samples", None)
    rng_seed = block.pop("sample_seed", 0)
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise SpecError(f"{where}.samples must be an integer >= 1, got {n!r}")
    if not block:
        raise SpecError(f"{where} samples no field")
    _check_fields(where, block, fields)
    rng = np.random.default_rng(rng_seed)
    draws: dict[str, Callable[[], Any]] = {}
    for name, spec in block.items():
        draws[name] = _sampler(f"{where}.{name}", spec, rng)
    return [{name: draw() for name, draw in draws.items()} for _ in range(n)]


def _sampler(where: str, spec: Any, rng: np.random.Generator) -> Callable[[], Any]:
    if isinstance(spec, list):
        if not spec:
            raise SpecError(f"{where}: an empty list of choices")
        return lambda: spec[int(rng.integers(len(spec)))]
    if not (
        isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in DISTRIBUTIONS
    ):
        raise SpecError(
            f"{where} must be a list of choices or one of "
            f"{{uniform|log_uniform|int_uniform = [low, high]}}, got {spec!r}"
        )
    kind, bounds = next(iter(spec.items()))
    ok = (
        isinstance(bounds, list)
        and len(bounds) == 2
        and all(isinstance(b, int | float) and not isinstance(b, bool) for b in bounds)
        and bounds[0] < bounds[1]
    )
    if not ok or (kind == "log_uniform" and bounds[0] <= 0):
        raise SpecError(
            f"{where}: {kind} needs [low, high] with low < high (and low > 0 for log_uniform), got {bounds!r}"
        )
    low, high = bounds
    if kind == "uniform":
        return lambda: round(float(rng.uniform(low, high)), 6)
    if kind == "log_uniform":
        return lambda: float(f"{np.exp(rng.uniform(np.log(low), np.log(high))):.6g}")
    return lambda: int(rng.integers(int(low), int(high) + 1))


# -- trainers: what a field is, how a run's config is completed and run ----------------------
@dataclass(frozen=True)
class TrainerSpec:
    """How one trainer is swept: its fields, its full config, its run."""

    fields: Callable[[Spec], set[str]]
    resolve: Callable[[Spec, dict[str, Any]], dict[str, Any]]
    """The full, validated config of a run (raises ValueError on a bad value)."""
    seed_field: str = "seed"


def _a2c_fields(spec: Spec) -> set[str]:
    from gmrl_lite.a2c import A2CConfig

    return {f.name for f in dataclasses.fields(A2CConfig)}


def _a2c_resolve(spec: Spec, point: dict[str, Any]) -> dict[str, Any]:
    import torch

    from gmrl_lite.a2c import A2CConfig
    from gmrl_lite.optim import GMAdam

    values = {k: tuple(v) if isinstance(v, list) else v for k, v in point.items()}
    seed, size = values.get("seed", 0), spec.seed_block
    values["block"] = tuple(
        sorted(s for s in {*spec.seeds, seed} if s // size == seed // size)
    )
    config = A2CConfig(**values)
    # the GM settings are checked by the optimizer: build one on a dummy tensor
    GMAdam([torch.zeros(1, requires_grad=True)], **config.optimizer_kwargs())
    return json.loads(json.dumps(dataclasses.asdict(config)))


def _ppo_fields(spec: Spec) -> set[str]:
    from gmrl_lite import ppo

    return {f.name for f in dataclasses.fields(ppo.Config)}


def _ppo_resolve(spec: Spec, point: dict[str, Any]) -> dict[str, Any]:
    from gmrl_lite import ppo

    cfg = ppo.make_config(**point)
    return json.loads(json.dumps(dataclasses.asdict(cfg), default=list))


def _notebook_path(spec: Spec) -> Path:
    if not spec.notebook:
        raise SpecError('trainer "notebook" needs notebook = "path/to/notebook.ipynb"')
    path = Path(spec.notebook)
    if not path.is_file():
        raise SpecError(f"notebook {path} does not exist")
    return path


def _notebook_parameters(spec: Spec) -> dict[str, Any]:
    import papermill

    found = papermill.inspect_notebook(str(_notebook_path(spec)))
    if not found:
        raise SpecError(f"notebook {spec.notebook} has no cell tagged parameters")
    return {name: ast.literal_eval(p["default"]) for name, p in found.items()}


def _notebook_resolve(spec: Spec, point: dict[str, Any]) -> dict[str, Any]:
    defaults = _notebook_parameters(spec)
    for name, value in point.items():
        default = defaults[name]
        numeric = (int, float)
        same = type(value) is type(default) or (
            isinstance(value, numeric)
            and isinstance(default, numeric)
            and not isinstance(value, bool)
            and not isinstance(default, bool)
        )
        if not same:
            raise ValueError(
                f"{name} must be like its default {default!r} ({type(default).__name__}), got {value!r}"
            )
    return {"notebook": str(spec.notebook), "parameters": {**defaults, **point}}


TRAINER_SPECS: dict[str, TrainerSpec] = {
    "robot-cell": TrainerSpec(_a2c_fields, _a2c_resolve),
    "ppo": TrainerSpec(_ppo_fields, _ppo_resolve),
    "notebook": TrainerSpec(
        lambda spec: set(_notebook_parameters(spec)),
        _notebook_resolve,
        seed_field="seed",
    ),
}


def run_key(trainer: str, config: dict[str, Any]) -> str:
    """A short hash of the trainer and full config: the run's file name."""
    text = json.dumps({"trainer": trainer, "config": config}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Run:
    """One planned run."""

    key: str
    point: dict[str, Any]
    """The spec's values for this run (base, block, seed)."""
    config: dict[str, Any]
    """The full resolved config."""


def plan(spec: Spec) -> list[Run]:
    """Every run of the spec, validated (SpecError names a bad entry)."""
    trainer = TRAINER_SPECS.get(spec.trainer)
    points = spec.points()
    runs, seen = [], set()
    for point in points:
        try:
            config = trainer.resolve(spec, point)
        except (ValueError, TypeError) as err:
            where = ", ".join(
                f"{k}={v!r}" for k, v in point.items() if k not in spec.base
            )
            raise SpecError(f"bad value in the run {where}: {err}") from err
        key = run_key(spec.trainer, config)
        if key not in seen:  # two points that resolve to one config: one run
            seen.add(key)
            runs.append(Run(key, point, config))
    return runs


# -- running one config (in a worker: plain functions, picklable) ---------------------------
def execute(
    trainer: str, runs: list[tuple[str, dict[str, Any]]], tables: str | None = None
) -> list[dict[str, Any]]:
    """Run one unit of work, (key, config) pairs: one run, or a robot-cell
    seed block trained at once.  Returns per run {"summary": flat metrics,
    "curve": rows, "seconds" (the unit's wall time over its runs), "host"};
    with `tables`, robot-cell runs also write TABLES/<key>/*.parquet.  Runs
    in a worker process (one torch thread)."""
    import torch

    torch.set_num_threads(1)
    started = time.perf_counter()
    if trainer == "robot-cell":
        outs = _run_a2c(runs, tables)
    else:
        outs = [{"ppo": _run_ppo, "notebook": _run_notebook}[trainer](runs[0][1])]
    seconds = (time.perf_counter() - started) / len(runs)
    host = socket.gethostname()
    return [
        {"summary": s, "curve": c, "seconds": seconds, "host": host} for s, c in outs
    ]


def units(trainer: str, runs: list[Run]) -> list[list[Run]]:
    """The units of work: robot-cell runs of one setting and seed block
    together (their configs differ only in the seed), every other run alone."""
    if trainer != "robot-cell":
        return [[r] for r in runs]
    groups: dict[str, list[Run]] = {}
    for r in runs:
        setting = {k: v for k, v in r.config.items() if k != "seed"}
        groups.setdefault(json.dumps(setting, sort_keys=True), []).append(r)
    # block by block across the settings: a study cut short stays balanced
    return sorted(groups.values(), key=lambda u: min(r.config["seed"] for r in u))


def _flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}_"))
        elif v is None or isinstance(v, bool | int | float | str):
            out[f"{prefix}{k}"] = v
    return out


def robot_cell_curve(result: Any, bin_episodes: int = 50) -> list[dict[str, Any]]:
    """Per `bin_episodes` training episodes: reward, success rate, task
    time, λ and Σ|M∘u| (mean and max over the bin's updates), floats to 6
    significant digits."""
    from gmrl_lite.cell_records import round_figures

    ep = result.episodes[result.episodes.phase == "train"].copy()
    ep["episode_bin"] = (ep.episode - 1) // bin_episodes * bin_episodes + bin_episodes
    curve = ep.groupby("episode_bin").agg(
        reward=("reward_scara", "mean"),
        success=("success", "mean"),
        steps=("steps", "mean"),
        lam=("lam_scara", "mean"),
    )
    up = result.updates.copy()
    up["episode_bin"] = (
        up.episode.clip(lower=1) - 1
    ) // bin_episodes * bin_episodes + bin_episodes
    grads = up.groupby("episode_bin").update_abs_sum.agg(
        update_abs_sum="mean", update_abs_max="max"
    )
    curve = curve.join(grads, how="left").reset_index()
    return round_figures(json.loads(curve.to_json(orient="records")))


def _run_a2c(
    runs: list[tuple[str, dict[str, Any]]], tables: str | None
) -> list[tuple[dict[str, Any], list[dict[str, Any]]]]:
    from gmrl_lite.a2c import A2CConfig, train
    from gmrl_lite.cell_records import write_tables as write_run_tables

    first = runs[0][1]
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in first.items()}
    results = {r.config.seed: r for r in train(A2CConfig(**values), progress=False)}
    outs = []
    for key, config in runs:
        result = results[config["seed"]]
        if tables is not None:
            write_run_tables(result, Path(tables) / key)
        outs.append((_flat(result.summary), robot_cell_curve(result)))
    return outs


def _run_ppo(config: dict[str, Any]) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    from gmrl_lite import ppo

    values = {k: v for k, v in config.items() if k != "preset"}
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    cfg = ppo.make_config(preset=config.get("preset", "auto"), **values)
    summary = ppo.run(cfg)
    keep = ("global_step", "avg_return", "episode_return", "lam", "update_abs_sum")
    curve = [{k: row[k] for k in keep if k in row} for row in summary.pop("metrics")]
    # the evaluations as curve rows of their own: global_step, eval_return
    curve += [
        {"global_step": e["global_step"], "eval_return": e["eval_return"]}
        for e in summary.pop("evals", [])
    ]
    return _flat(summary), json.loads(json.dumps(curve))


def _run_notebook(
    config: dict[str, Any],
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    import papermill

    from gmrl_lite.notebook import read_records

    path = Path(config["notebook"]).resolve()
    with tempfile.TemporaryDirectory() as tmp:
        executed = Path(tmp) / path.name
        papermill.execute_notebook(
            str(path),
            str(executed),
            parameters=config["parameters"],
            cwd=str(path.parent),
            progress_bar=False,
            kernel_name="python3",
        )
        records = read_records(executed)
    return _flat(records), []


# -- the driver --------------------------------------------------------------------------------
def _run_file(out: Path, key: str) -> Path:
    return out / "runs" / f"{key}.json"


def _read_run(out: Path, key: str) -> dict[str, Any] | None:
    """The run's file if it exists and is a complete result, else None."""
    try:
        data = json.loads(_run_file(out, key).read_text())
    except (OSError, ValueError):
        return None
    return data if "summary" in data else None


def _has_run_file(out: Path, key: str) -> bool:
    return _read_run(out, key) is not None


def _tabled(out: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The rows already in OUT/results.csv and OUT/curves.csv (empty if none);
    pandas 3 reads floats back exactly, so rewriting them changes nothing."""
    frames = []
    for name in ("results.csv", "curves.csv"):
        try:
            frames.append(pd.read_csv(out / name, dtype={"key": str}))
        except (FileNotFoundError, pd.errors.EmptyDataError):
            frames.append(pd.DataFrame(columns=["key"]))
    return frames[0], frames[1]


def finished_keys(out: Path, runs: list[Run]) -> set[str]:
    """Keys of `runs` that are finished: a complete run file, or a row in
    OUT/results.csv (the committed record, kept when `runs/` is absent)."""
    tabled = set(_tabled(out)[0]["key"])
    return {r.key for r in runs if r.key in tabled or _has_run_file(out, r.key)}


def _exit_with_parent(parent: int) -> None:
    """Pool-worker initializer: exit once the driver that made the pool is gone.

    A driver killed by a signal runs no cleanup, and its workers would go on
    for hours with runs whose results nobody can write any more."""
    import threading

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _executor(address: str, workers: int):
    """(submit, as_completed, close) for local processes or a Dask scheduler."""
    if address == "local":
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        pool = ProcessPoolExecutor(
            workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_exit_with_parent,
            initargs=(os.getpid(),),
        )
        return pool.submit, as_completed, lambda: pool.shutdown(cancel_futures=True)
    from distributed import Client
    from distributed import as_completed as dask_completed

    client = Client("tcp://" + address.removeprefix("dask://"), timeout=30)

    def submit(fn: Callable, *args: Any):
        return client.submit(fn, *args, pure=False, retries=2)

    return submit, dask_completed, client.close


def run_sweep(
    spec: Spec,
    *,
    executor: str = "local",
    workers: int | None = None,
    progress: bool = True,
    command: list[str] | None = None,
    max_restarts: int = 2,
) -> pd.DataFrame:
    """Run every unfinished run of `spec`; returns the results table.

    `executor`: "local" (processes on this machine) or "dask://host:port".
    A local worker that dies (killed, out of memory) breaks the pool: the
    pool is rebuilt and the unfinished runs resubmitted, `max_restarts` times.
    """
    from tqdm.auto import tqdm

    if executor != "local" and not executor.startswith("dask://"):
        raise ValueError(
            f"executor must be 'local' or 'dask://host:port', got {executor!r}"
        )
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    runs = plan(spec)
    out = spec.out
    (out / "runs").mkdir(parents=True, exist_ok=True)
    for stale in (out / "runs").glob("**/.*.tmp"):  # a driver killed mid-write
        stale.unlink(missing_ok=True)
    done = finished_keys(out, runs)
    todo = [r for r in runs if r.key not in done]
    where = f"{executor} ({workers} workers)" if executor == "local" else executor
    print(
        f"{spec.name}: {len(runs)} runs, {len(runs) - len(todo)} already done, "
        f"{len(todo)} to run on {where}"
    )
    started = time.perf_counter()
    provenance = _provenance(command)
    _write_provenance(spec, runs, 0, executor, workers, 0.0, provenance, session=False)
    bar = tqdm(total=len(todo), disable=not progress, unit="run", desc=spec.name)
    tables = str(out / "runs") if spec.tables else None
    made, restarts = 0, 0
    try:
        while todo:
            pending = {r.key for r in todo}
            work = [
                u for u in units(spec.trainer, runs) if pending & {r.key for r in u}
            ]
            submit, completed, close = _executor(executor, workers)
            futures = {
                submit(execute, spec.trainer, [(r.key, r.config) for r in u], tables): u
                for u in work
            }
            try:
                for future in completed(list(futures)):
                    for run, result in zip(
                        futures[future], future.result(), strict=True
                    ):
                        if run.key not in pending:
                            continue  # finished before, in an earlier session
                        write_json(
                            _run_file(out, run.key),
                            {
                                "key": run.key,
                                "trainer": spec.trainer,
                                "point": run.point,
                                "config": run.config,
                                **result,
                                "provenance": provenance,
                            },
                            rows="curve" if spec.trainer == "robot-cell" else None,
                        )
                        made += 1
                        bar.update(1)
                todo = []
            except Exception as err:
                from concurrent.futures.process import BrokenProcessPool

                if not isinstance(err, BrokenProcessPool) or restarts >= max_restarts:
                    raise
                restarts += 1
                todo = [r for r in todo if not _has_run_file(out, r.key)]
                print(
                    f"a worker died ({err}); restarting the pool for {len(todo)} runs"
                )
            finally:
                close()
    finally:
        bar.close()
        table = write_tables(spec, runs)
        _write_provenance(
            spec,
            runs,
            made,
            executor,
            workers,
            time.perf_counter() - started,
            provenance,
        )
    return table


def write_tables(spec: Spec, runs: list[Run] | None = None) -> pd.DataFrame:
    """Rebuild OUT/results.csv and OUT/curves.csv, in plan order, from the
    finished run files; a planned run with no file keeps its existing rows."""
    runs = plan(spec) if runs is None else runs
    old_rows, old_curves = _tabled(spec.out)
    old_rows = old_rows.set_index(old_rows["key"], drop=False)
    old_curves = {key: part for key, part in old_curves.groupby("key", sort=False)}
    rows, curves = [], []
    columns = spec.swept_fields()
    for run in runs:
        data = _read_run(spec.out, run.key)
        if data is None:
            if run.key in old_rows.index:
                rows.append(old_rows.loc[run.key].to_dict())
                if run.key in old_curves:
                    curves += old_curves[run.key].to_dict(orient="records")
            continue
        point = {name: run.config.get(name, run.point.get(name)) for name in columns}
        if spec.trainer == "notebook":
            point = {name: run.config["parameters"].get(name) for name in columns}
        point = {
            k: json.dumps(v) if isinstance(v, list) else v for k, v in point.items()
        }
        rows.append(
            {
                "key": run.key,
                **point,
                **data["summary"],
                "seconds": data["seconds"],
                # which swept fields this run's block set (the others: defaults)
                "set_fields": json.dumps(sorted(set(run.point) & set(columns))),
            }
        )
        curves += [{"key": run.key, **row} for row in data["curve"]]
    table = pd.DataFrame(rows)
    write_table(spec.out / "results.csv", table)
    write_table(spec.out / "curves.csv", pd.DataFrame(curves))
    return table


def _provenance(command: list[str] | None) -> dict[str, Any]:
    from gmrl_lite.config import provenance

    return provenance(command)


def _write_provenance(
    spec: Spec,
    runs: list[Run],
    made: int,
    executor: str,
    workers: int,
    seconds: float,
    provenance: dict[str, Any],
    session: bool = True,
) -> None:
    """Write OUT/PROVENANCE.json; `session`: append this session's figures
    (False at the start of a sweep: the folder says what makes it at once)."""
    path = spec.out / "PROVENANCE.json"
    previous = json.loads(path.read_text()) if path.exists() else {}
    sessions = [*previous.get("sessions", [])]
    if session:
        sessions.append(
            {
                "runs_made": made,
                "executor": executor,
                "workers": workers if executor == "local" else None,
                "seconds": round(seconds, 1),
                **provenance,
            }
        )
    write_json(
        path,
        {
            "sweep": spec.name,
            "command": provenance["command"],
            "runs": len(runs),
            "runs_finished": len(finished_keys(spec.out, runs)),
            "trainer": spec.trainer,
            "seeds": spec.seeds,
            "base": spec.base,
            "grid": spec.grid,
            "sample": spec.sample,
            "version": provenance["gmrl_lite"],
            "commit": provenance["git_commit"],
            "date": provenance["date"],
            "sessions": sessions,
        },
    )


def load(out: str | Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(results, curves) of a sweep folder."""
    out = Path(out)
    if not (out / "results.csv").exists():
        raise FileNotFoundError(f"{out}: no results.csv (run the sweep first)")
    return _tabled(out)


def main(argv: Iterable[str] | None = None) -> int:
    """`python -m gmrl_lite sweep SPEC [--executor ...] [--workers N]`."""
    argv = list(sys.argv[2:] if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog="python -m gmrl_lite sweep", description=__doc__.split("\n")[0]
    )
    parser.add_argument("spec", type=Path, help="the sweep spec (.toml, .yaml or .yml)")
    parser.add_argument(
        "--executor",
        default="local",
        help="local (processes on this machine, the default) or dask://host:port",
    )
    parser.add_argument(
        "--workers", type=int, default=None, help="local processes (default: all cores)"
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="override the spec's out"
    )
    parser.add_argument(
        "--dry-run",
        action="store_true",
        help="check the spec and list the runs, run nothing",
    )
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    if args.executor != "local" and not args.executor.startswith("dask://"):
        parser.error(
            f"--executor must be local or dask://host:port, got {args.executor!r}"
        )
    try:
        spec = Spec.from_file(args.spec)
        if args.out is not None:
            spec.out = args.out
        runs = plan(spec)
    except SpecError as err:
        parser.error(f"{args.spec}: {err}")
    if args.dry_run:
        todo = len(runs) - len(finished_keys(spec.out, runs))
        print(f"{spec.name}: {len(runs)} runs, {todo} to run, into {spec.out}")
        for run in runs[:20]:
            print(" ", run.key, run.point)
        return 0
    run_sweep(
        spec,
        executor=args.executor,
        workers=args.workers,
        progress=not args.no_progress,
        command=["python", "-m", "gmrl_lite", "sweep", *argv],
    )
    return 0


__all__ = [
    "Run",
    "Spec",
    "SpecError",
    "execute",
    "finished_keys",
    "load",
    "main",
    "plan",
    "run_sweep",
    "write_tables",
]
