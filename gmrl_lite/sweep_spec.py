"""A sweep spec: what to run (`Spec`), read from TOML or YAML and checked
entry by entry; `Spec.points` expands its grid and sample blocks into every
run's overrides.  Running them is `gmrl_lite.sweep`'s."""

from __future__ import annotations

import ast
import dataclasses
import importlib
import itertools
import json
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gmrl_lite.config import is_count

TRAINERS = ("robot-cell", "ppo", "notebook")
DISTRIBUTIONS = ("uniform", "log_uniform", "int_uniform")


class SpecError(ValueError):
    """A malformed sweep spec (or sweep option); the message names the entry."""


def check(ok: Any, message: str) -> None:
    """SpecError(message) unless `ok`."""
    if not ok:
        raise SpecError(message)


@dataclass
class Spec:
    """What to sweep: see the module docstring."""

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
        check(path.is_file(), f"spec file {path} does not exist")
        check(
            path.suffix in (".toml", ".yaml", ".yml"),
            f"spec file {path}: the suffix must be .toml, .yaml or .yml",
        )
        try:  # PyYAML comes with the course extra
            yaml = None if path.suffix == ".toml" else importlib.import_module("yaml")
            raw = (
                yaml.safe_load(path.read_text())
                if yaml
                else tomllib.loads(path.read_text())
            )
        except Exception as err:  # the parsers' own errors name line and column
            raise SpecError(f"spec file {path} does not parse: {err}") from err
        return cls.from_dict(raw)

    @classmethod
    def from_dict(cls, raw: Any) -> Spec:
        """A spec from its parsed file content (checked by `points`)."""
        check(isinstance(raw, dict), "a spec must be a table of keys (name, ...)")
        keys = sorted(f.name for f in dataclasses.fields(cls))
        if unknown := sorted(set(raw) - set(keys)):
            raise SpecError(f"unknown spec key {unknown[0]!r}; allowed: {keys}")
        for key in ("name", "trainer", "out"):
            check(key in raw, f"the spec needs {key!r}")
        return cls(**{**raw, "name": str(raw["name"]), "out": Path(raw["out"])})

    def points(self) -> list[dict[str, Any]]:
        """Every run's overrides (base, block values, seed); SpecError names a bad entry."""
        check(
            self.trainer in TRAINERS,
            f"trainer must be one of {list(TRAINERS)}, got {self.trainer!r}",
        )
        fields, seeds, size = trainer_fields(self), self.seeds, self.seed_block
        check(isinstance(self.base, dict), "base must be a table of field = value")
        check(
            isinstance(seeds, list) and seeds and all(map(is_count, seeds)),
            f"seeds must be a non-empty list of integers >= 0, got {seeds!r}",
        )
        check(is_count(size, 1), f"seed_block must be an integer >= 1, got {size!r}")
        check(
            self.trainer == "robot-cell" or (size == 1 and not self.tables),
            "seed_block and tables are options of the robot-cell trainer",
        )
        check(
            self.grid or self.sample,
            "the spec has no [[grid]] or [[sample]] block: nothing to run",
        )
        _check_fields("base", self.base, fields)
        blocks = []
        for k in ("grid", "sample"):
            check(
                not isinstance(getattr(self, k), dict),
                f"{k} must be a list of blocks ([[{k}]] in TOML)",
            )
            blocks += [(f"{k}[{i}]", b) for i, b in enumerate(getattr(self, k))]
        runs: dict[str, dict[str, Any]] = {}  # blocks may overlap: one run each
        for point in (p for where, b in blocks for p in _block(where, b, fields)):
            for seed in seeds:
                run = {**self.base, **point}
                run.setdefault("seed", seed)
                runs.setdefault(json.dumps(run, sort_keys=True), run)
        return list(runs.values())


def _check_fields(where: str, values: dict[str, Any], fields: dict[str, Any]) -> None:
    for name in values:
        check(
            name in fields,
            f"{where}: unknown field {name!r}; fields are {sorted(fields)}",
        )


def _block(where: str, block: Any, fields: dict[str, Any]) -> list[dict[str, Any]]:
    """The points of a grid block (its product) or a sample block (its draws)."""
    if where.startswith("grid"):
        check(
            isinstance(block, dict) and block,
            f"{where} must be a non-empty table of field = [values]",
        )
        _check_fields(where, block, fields)
        for name, values in block.items():
            check(
                isinstance(values, list) and values,
                f"{where}.{name} must be a non-empty list of values, got {values!r}",
            )
        return [
            dict(zip(block, c, strict=True)) for c in itertools.product(*block.values())
        ]
    check(isinstance(block, dict), f"{where} must be a table")
    block = dict(block)
    n, rng_seed = block.pop("samples", None), block.pop("sample_seed", 0)
    check(is_count(n, 1), f"{where}.samples must be an integer >= 1, got {n!r}")
    check(block, f"{where} samples no field")
    _check_fields(where, block, fields)
    rng = np.random.default_rng(rng_seed)
    draws = {name: _sampler(f"{where}.{name}", s, rng) for name, s in block.items()}
    return [{name: draw() for name, draw in draws.items()} for _ in range(n)]


def _sampler(where: str, spec: Any, rng: np.random.Generator) -> Callable[[], Any]:
    if isinstance(spec, list):
        check(spec, f"{where}: an empty list of choices")
        return lambda: spec[int(rng.integers(len(spec)))]
    check(
        isinstance(spec, dict) and len(spec) == 1 and [*spec][0] in DISTRIBUTIONS,
        f"{where} must be a list of choices or one of "
        f"{{uniform|log_uniform|int_uniform = [low, high]}}, got {spec!r}",
    )
    [(kind, bounds)] = spec.items()
    ok = isinstance(bounds, list) and len(bounds) == 2 and all(map(is_real, bounds))
    check(
        ok and bounds[0] < bounds[1] and (kind != "log_uniform" or bounds[0] > 0),
        f"{where}: {kind} needs [low, high] with low < high (and low > 0 for "
        f"log_uniform), got {bounds!r}",
    )
    low, high = bounds
    if kind == "uniform":
        return lambda: round(float(rng.uniform(low, high)), 6)
    if kind == "log_uniform":
        return lambda: float(f"{np.exp(rng.uniform(np.log(low), np.log(high))):.6g}")
    return lambda: int(rng.integers(int(low), int(high) + 1))


def is_real(x: Any) -> bool:
    """Whether `x` is an int or float (not a bool)."""
    return isinstance(x, int | float) and not isinstance(x, bool)


def trainer_fields(spec: Spec) -> dict[str, Any]:
    """The trainer's config fields (a notebook's parameters, with their defaults)."""
    if spec.trainer == "robot-cell":
        from gmrl_lite.a2c import A2CConfig as config
    elif spec.trainer == "ppo":
        from gmrl_lite.ppo import Config as config
    else:
        import papermill

        check(spec.notebook, 'trainer "notebook" needs notebook = "path.ipynb"')
        check(Path(spec.notebook).is_file(), f"notebook {spec.notebook} is missing")
        found = papermill.inspect_notebook(str(spec.notebook))
        check(found, f"notebook {spec.notebook} has no cell tagged parameters")
        return {name: ast.literal_eval(p["default"]) for name, p in found.items()}
    return dict.fromkeys(f.name for f in dataclasses.fields(config))
