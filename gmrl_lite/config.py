"""Dataclass configs on the command line, and small file helpers.

A config is a `@dataclass` with a one-line docstring under every field (as
CleanRL writes them); `add_arguments` turns each field into `--field-name`
with that docstring as its help, and `from_arguments` builds the config back.
Files are written atomically: to a temporary name, then renamed.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import csv
import dataclasses
import inspect
import io
import itertools
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
import typing
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any


def field_docs(cls: type) -> dict[str, str]:
    """The docstring under each field of dataclass `cls` and of the dataclasses
    it inherits from (a redeclared field's own docstring wins)."""
    docs = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        body = ast.parse(textwrap.dedent(inspect.getsource(klass))).body[0].body
        for node, nxt in itertools.pairwise(body):
            doc = (
                ast.get_docstring(ast.Module([nxt], []))
                if isinstance(nxt, ast.Expr)
                else None
            )
            if isinstance(node, ast.AnnAssign) and doc is not None:
                docs[node.target.id] = " ".join(doc.split())
    return docs


def _parse_bool(text: str) -> bool:
    if text.lower() in ("true", "yes", "on", "1"):
        return True
    if text.lower() in ("false", "no", "off", "0"):
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")


def _parser_for(annotation: Any) -> Any:
    """A string → value converter for a field annotation: bool, int, float,
    str, a tuple of sizes ("20x20" or "20,20") or a union with None."""
    if annotation is bool:
        return _parse_bool
    if typing.get_origin(annotation) is tuple:
        return lambda s: tuple(int(x) for x in s.replace("x", ",").split(",") if x)
    if not (args := typing.get_args(annotation)):
        return annotation

    def convert(s: str) -> Any:  # a union such as `float | None` or `int | str`
        if s.lower() == "none" and type(None) in args:
            return None
        for kind in (k for k in (int, float, str) if k in args):
            with contextlib.suppress(ValueError):
                return kind(s)
        raise ValueError(s)

    return convert


def add_arguments(
    parser: argparse.ArgumentParser,
    cls: type,
    skip: tuple[str, ...] = (),
    unset: bool = False,
) -> None:
    """One `--name` option per field of dataclass `cls` (default: the field's;
    with `unset`, none: an option not given is absent from the namespace, for
    configs whose other values come from elsewhere, such as a preset)."""
    docs, hints = field_docs(cls), typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        default = f.default_factory() if f.default is dataclasses.MISSING else f.default
        parser.add_argument(
            f"--{f.name.replace('_', '-')}",
            dest=f.name,
            type=_parser_for(hints[f.name]),
            default=argparse.SUPPRESS if unset else default,
            metavar=f.name.upper(),
            help=f"{docs.get(f.name, '')} (default: {default})",
        )


def from_arguments(cls: type, args: argparse.Namespace, **overrides: Any) -> Any:
    """The dataclass `cls` built from parsed arguments."""
    names = [f.name for f in dataclasses.fields(cls) if hasattr(args, f.name)]
    return cls(**{**{name: getattr(args, name) for name in names}, **overrides})


@contextlib.contextmanager
def _replacing(path: Path) -> Iterator[str]:
    """A temporary file beside `path` that replaces it once the block completes
    (and is removed if the block fails)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write `data` to `path` through a temporary file in the same folder."""
    with _replacing(path) as tmp:
        Path(tmp).write_bytes(data.encode() if isinstance(data, str) else data)


def write_json(path: Path, obj: Any, rows: str | None = None) -> None:
    """Atomically write `obj` as `dumps_json(obj, rows)`."""
    write_atomic(path, dumps_json(obj, rows) + "\n")


def dumps_json(obj: Any, rows: str | None = None) -> str:
    """`obj` as indented JSON, keys sorted; with `rows`, each dict of the
    list obj[rows] on one line (about 30 % shorter for a run's curve)."""
    if rows is None or not isinstance(obj.get(rows), list):
        return json.dumps(obj, indent=2, sort_keys=True, default=str)
    mark = f"\0{rows}"
    text = json.dumps({**obj, rows: mark}, indent=2, sort_keys=True, default=str)
    lines = [json.dumps(r, sort_keys=True, default=str) for r in obj[rows]]
    body = "[\n" + ",\n".join("    " + line for line in lines) + "\n  ]"
    return text.replace(json.dumps(mark), body if lines else "[]", 1)


def write_rows(path: Path, rows: list[dict[str, Any]]) -> None:
    """Atomically write dicts as CSV rows (columns: every key, first seen
    first; a missing value is an empty cell) with the standard library only."""
    text = io.StringIO()
    keys = list(dict.fromkeys(k for row in rows for k in row))
    writer = csv.DictWriter(text, fieldnames=keys)
    writer.writeheader()
    writer.writerows(rows)
    write_atomic(path, text.getvalue())


def write_table(path: Path, df: Any) -> None:
    """Atomically write a pandas DataFrame as Parquet (`.parquet`) or CSV."""
    with _replacing(path) as tmp:
        if Path(path).suffix != ".parquet":
            df.to_csv(tmp, index=False)
            return
        # zstd; integers delta-, floats (float16 too) byte-split
        kinds = {c: df[c].dtype.kind for c in df.columns}
        encoding = {c: "DELTA_BINARY_PACKED" for c, k in kinds.items() if k in "iu"}
        encoding.update({c: "BYTE_STREAM_SPLIT" for c, k in kinds.items() if k == "f"})
        df.to_parquet(
            tmp,
            index=False,
            compression="zstd",
            compression_level=9,
            use_dictionary=[c for c in df.columns if c not in encoding],
            column_encoding=encoding,
        )


def to_bytes(obj: Any) -> bytes:
    """`torch.save` of `obj` (tensors, dicts, lists), as bytes for `write_atomic`."""
    import torch

    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


def git(*args: str) -> str:
    """The output of `git ARGS` in this package's checkout ("" without git)."""
    try:
        done = subprocess.run(
            ["git", *args], capture_output=True, text=True, cwd=Path(__file__).parent
        )
    except OSError:
        return ""
    return done.stdout.strip() if done.returncode == 0 else ""


def provenance(command: list[str] | None = None) -> dict[str, Any]:
    """Who made a result: the command, package and torch versions, git
    commit (and whether the tree had uncommitted changes), date (UTC)."""
    import torch

    import gmrl_lite

    command = command or ["python", "-m", "gmrl_lite", *sys.argv[1:]]
    return {
        "command": " ".join(command),
        "gmrl_lite": gmrl_lite.__version__,
        "torch": torch.__version__,
        "git_commit": git("rev-parse", "HEAD") or None,
        "git_dirty": bool(git("status", "--porcelain", "--untracked-files=no")),
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def check_fields(config: Any, names: dict[str, str], **rules: tuple[bool, str]) -> None:
    """ValueError naming the first field of `config` whose rule fails: `rules`
    maps a field to (whether its value is allowed, what is allowed), checked
    first; `names` maps a kind of `KINDS` (e.g. "an integer >= 1") to the
    space-separated fields it covers."""
    for kind, fields in names.items():
        for name in fields.split():
            rules[name] = (KINDS[kind](getattr(config, name)), kind)
    for name, (ok, allowed) in rules.items():
        if not ok:
            raise ValueError(f"{name} must be {allowed}, got {getattr(config, name)!r}")


def is_count(value: Any, low: int = 0) -> bool:
    """Whether `value` is an int (not a bool) >= `low`."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= low


def is_number(value: Any, low: float = -math.inf, high: float = math.inf) -> bool:
    """Whether `value` is a finite int or float (not a bool) in [low, high]."""
    real = isinstance(value, int | float) and not isinstance(value, bool)
    return real and math.isfinite(value) and low <= value <= high


@contextlib.contextmanager
def new_folder(out: Path) -> Iterator[Path]:
    """A folder built as `<out>.partial` and renamed to `out` (replacing it)
    once the block completes, so that `out` is never half-written."""
    out = Path(out)
    partial = out.with_name(out.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    yield partial
    shutil.rmtree(out, ignore_errors=True)
    os.replace(partial, out)


def parse_seeds(text: str) -> tuple[int, ...]:
    """ "0-9", "3" or "0,2,5-7" → the seeds, in order; ValueError if empty or repeated."""
    seeds: list[int] = []
    try:
        for part in filter(None, text.replace(" ", "").split(",")):
            lo, _, hi = part.partition("-")
            seeds += range(int(lo), int(hi or lo) + 1)
    except ValueError:
        raise ValueError(f"--seeds {text!r} must look like 0-9 or 0,2,5-7") from None
    if not seeds:
        raise ValueError(f"--seeds {text!r} names no seed (lo-hi needs lo <= hi)")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds {text!r} names a seed twice")
    return tuple(seeds)


def check_writable(root: Path, folders: list[Path]) -> None:
    """Before a run writes anything: every folder in `folders` is empty or
    new, and `root` can be written (FileExistsError or OSError otherwise)."""
    for out in folders:
        if out.exists() and any(out.iterdir()):
            raise FileExistsError(f"{out} is not empty; choose another --out")
    try:
        root.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=root).close()
    except OSError as err:
        reason = err.strerror or err
        raise OSError(f"cannot write the run folder {root}: {reason}") from None


@dataclasses.dataclass
class GMConfig:
    """Gradient monitoring's settings (GMAdam's arguments), inherited by every
    trainer's config: a GM setting added here is a setting of every trainer
    and an option of its command line.  Defaults: the paper's PPO MuJoCo set
    (SPEC §2); a trainer whose paper set differs redeclares those fields."""

    method: str = "wogm"
    """gradient monitoring: wogm (plain Adam), f-wgm, u-wgm, m-wgm or am-wgm"""
    lam: float = 0.5
    """λ, the learning factor of the mask threshold λμ"""
    zeta: float = 0.99
    """ζ, the masking momentum of M-WGM and AM-WGM"""
    alpha: float = 0.05
    """α, AM-WGM's change of λ at a schedule point"""
    eta_start: int | str | None = 150
    """first schedule point, in the trainer's iterations (PPO: rollouts), or first_success"""
    eta_repeat: int = 50
    """the trainer's iterations between schedule points"""
    mask_init: float = 1.0
    """initial value of the momentum matrix M_ζ"""
    rule: str = "improvement"
    """AM-WGM's rule for λ: improvement (sign-safe) or paper (the pseudo-code)"""
    placement: str = "update"
    """what the mask multiplies: update (Adam's u, the paper) or grad"""

    def __post_init__(self) -> None:
        """GMAdam's own range checks, on a dummy parameter (ValueError)."""
        import torch

        from gmrl_lite.optim import METHODS, GMAdam

        check_fields(self, {}, method=(self.method in METHODS, f"one of {METHODS}"))
        GMAdam([torch.zeros(1, requires_grad=True)], **self.optimizer_kwargs())

    def gm_kwargs(self) -> dict[str, Any]:
        """The GM settings, by name (GMAdam's keyword arguments)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(GMConfig)}

    def optimizer_kwargs(self) -> dict[str, Any]:
        """All of GMAdam's arguments (a trainer adds its learning rate, ...)."""
        return self.gm_kwargs()


KINDS: dict[str, Callable[[Any], bool]] = {
    "an integer >= 1": lambda x: is_count(x, 1),
    "an integer >= 0": is_count,
    "a finite number > 0": lambda x: is_number(x, 0) and x > 0,
    "a finite number >= 0": lambda x: is_number(x, 0),
    "a number in [0, 1]": lambda x: is_number(x, 0, 1),
    "a number in [0, 1)": lambda x: is_number(x, 0, 1) and x < 1,
    "a number > 0 or None": lambda x: x is None or (is_number(x, 0) and x > 0),
    "an integer >= 1 or None": lambda x: x is None or is_count(x, 1),
}
"""What a numeric setting may be (`check_fields`), each with its check."""
