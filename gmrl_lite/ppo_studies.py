"""What the PPO studies share: a resumable grid of runs, compact results
under ``data/<study>/``, provenance, and the statistics (IQM, bootstrap CIs).

Each finished run leaves ``data/<study>/runs/<env>__<method>__s<seed>.json``
(its summary, a thinned learning curve and its evaluations; no pickle); a
run whose file exists, or whose row is already in ``summary.csv`` (the
committed record: a fresh clone may hold the tables only), is skipped and its
rows are kept, so an interrupted study resumes where it stopped and nothing
stored is lost.  One folder holds one budget: a study of another budget into
it is refused, naming the folder to use instead.  Full run folders (model,
every iteration) go to ``runs/<study>/``, which is not committed.  After every run the aggregates are rebuilt:

* ``summary.csv``: one row per run (both metrics, wall time, final λ);
* ``curves.csv``: the thinned curves (global step, moving-average training
  return, λ, mean M_ζ);
* ``table.csv``: per env and method, IQM and 95 % bootstrap CI of the
  paper's metric (``max_avg_return``: the maximum over training of the moving
  average of training-episode returns) and of ``final_eval_return`` (the
  deterministic policy after training, 10 episodes);
* ``PROVENANCE.json``: command, package version, git commit, date, budget;
  a folder grown by several commands keeps each in ``sessions``.
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import json
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gmrl_lite.config import write_atomic as _write_atomic
from gmrl_lite.config import write_rows
from gmrl_lite.stats import bootstrap_ci, difference_ci, iqm  # noqa: F401  (also used by the notebooks)

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"
METRICS = ("max_avg_return", "final_eval_return")
CURVE_POINTS = 60


def run_name(env_id: str, method: str, seed: int) -> str:
    return f"{env_id.replace('/', '_')}__{method}__s{seed}"


def _thin(rows: list[dict[str, Any]], keys: Sequence[str], points: int) -> list[dict]:
    if len(rows) > points:
        idx = np.unique(np.linspace(0, len(rows) - 1, points).round().astype(int))
        rows = [rows[i] for i in idx]
    return [{k: _round(r.get(k)) for k in keys if k in r} for r in rows]


def _cells(results: list[dict[str, Any]]) -> set[tuple[str, str, int]]:
    """The (env_id, method, seed) of run results."""
    return {
        (r["summary"]["env_id"], r["summary"]["method"], r["summary"]["seed"])
        for r in results
    }


def _round(v: Any) -> Any:
    if isinstance(v, float):
        return None if not np.isfinite(v) else float(f"{v:.6g}")
    return v


def git_commit() -> str | None:
    try:
        return subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


class StudyFolderError(ValueError):
    """The results folder holds another budget's runs."""


class Study:
    """A grid env × method × seed with one step budget per env."""

    def __init__(
        self,
        name: str,
        envs: Sequence[str],
        methods: Sequence[str],
        seeds: Sequence[int],
        steps: dict[str, int],
        budget: str,
        overrides: dict[str, Any] | None = None,
        out: Path | None = None,
        runs_dir: Path | None = None,
    ) -> None:
        self.name, self.envs, self.methods, self.seeds = name, envs, methods, seeds
        self.steps, self.budget = steps, budget
        self.overrides = overrides or {}
        self.out = Path(out) if out else DATA / name
        self.runs_dir = Path(runs_dir) if runs_dir else ROOT / "runs" / name
        self._session_started: str | None = None  # names this command's session

    def grid(self) -> list[tuple[str, str, int]]:
        # seeds outermost: a partial study covers every env and method evenly
        return [(e, m, s) for s in self.seeds for e in self.envs for m in self.methods]

    def result_path(self, env_id: str, method: str, seed: int) -> Path:
        return self.out / "runs" / f"{run_name(env_id, method, seed)}.json"

    def run_one(self, env_id: str, method: str, seed: int) -> dict[str, Any]:
        from gmrl_lite import ppo

        cfg = ppo.make_config(
            env_id=env_id,
            method=method,
            seed=seed,
            total_timesteps=self.steps[env_id],
            **self.overrides,
        )
        folder = self.runs_dir / run_name(env_id, method, seed)
        s = ppo.run(cfg, folder)
        keys = ("global_step", "avg_return", "episode_return", "lam", "mean_momentum")
        result = {
            "summary": {
                k: _round(v) for k, v in s.items() if k not in ("metrics", "evals")
            },
            "budget": self.budget,
            "curve": _thin(s["metrics"], keys, CURVE_POINTS),
            "evals": [
                {
                    "global_step": e["global_step"],
                    "eval_return": _round(e["eval_return"]),
                }
                for e in s["evals"]
            ],
        }
        return result

    def _tabled(self, name: str) -> dict[tuple[str, str, int], list[dict[str, Any]]]:
        """Rows of OUT/<name>.csv by (env_id, method, seed); {} if none."""
        path = self.out / f"{name}.csv"
        by: dict[tuple[str, str, int], list[dict[str, Any]]] = {}
        for r in read_csv(path) if path.exists() else []:
            by.setdefault((r["env_id"], r["method"], r["seed"]), []).append(r)
        return by

    def stored_budgets(self) -> set[str]:
        """The budgets of the runs already in OUT (run files and summary.csv)."""
        found = {r.get("budget") for r in self.results()}
        found |= {rows[0]["budget"] for rows in self._tabled("summary").values()}
        return {str(b) for b in found if b is not None}

    def done(self) -> set[tuple[str, str, int]]:
        """Grid cells finished: a run file, or a row of summary.csv."""
        tabled = self._tabled("summary")
        return {g for g in self.grid() if self.result_path(*g).exists() or g in tabled}

    def check_folder(self) -> None:
        """StudyFolderError if OUT already holds runs of another budget."""
        other = self.stored_budgets() - {self.budget}
        if other:
            raise StudyFolderError(
                f"{self.out} holds the {sorted(other)} budget and this is "
                f"{self.budget!r}: one folder holds one budget; pass "
                f"--out {self.out}-{self.budget.replace('+', '-')} to keep both"
            )

    def run(self, command: str, log=print, workers: int = 1) -> int:
        """Run every missing cell of the grid on WORKERS processes; after each
        finished run, write its file and rebuild the aggregates (here, in the
        parent: workers only compute)."""
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.check_folder()
        (self.out / "runs").mkdir(parents=True, exist_ok=True)
        done = self.done()
        todo = [g for g in self.grid() if g not in done]
        log(
            f"study {self.name} ({self.budget}): {len(self.grid()) - len(todo)} of "
            f"{len(self.grid())} runs done, {len(todo)} to run",
        )
        if not todo:  # nothing made: the stored provenance still names its maker
            return 0
        self._session_started = None  # a new session in PROVENANCE.json
        self.write_provenance(command)
        t0 = time.perf_counter()
        for k, result in enumerate(self._results_of(todo, workers), 1):
            s = result["summary"]
            cell = (s["env_id"], s["method"], s["seed"])
            _write_atomic(self.result_path(*cell), json.dumps(result))
            log(
                f"[{k}/{len(todo)}] {' '.join(map(str, cell))}: "
                f"max avg {s['max_avg_return']}, final eval {s['final_eval_return']} "
                f"({s.get('train_seconds', 0):.0f} s; {time.perf_counter() - t0:.0f} s "
                "since start)",
            )
            self.aggregate()
            self.write_provenance(command)
        return 0

    def _results_of(self, todo: list[tuple[str, str, int]], workers: int):
        """The results of TODO's cells as they finish (one process, or a pool)."""
        if workers == 1:
            yield from (self.run_one(*cell) for cell in todo)
            return
        from gmrl_lite.sweep import _executor  # the sweeps' local process pool

        # each run sets its own torch threads (one: ppo.Trainer)
        submit, completed, close = _executor("local", min(workers, len(todo)))
        try:
            futures = [submit(self.run_one, *cell) for cell in todo]
            yield from (f.result() for f in completed(futures))
        finally:
            close()

    def results(self) -> list[dict[str, Any]]:
        out = []
        for path in sorted((self.out / "runs").glob("*.json")):
            out.append(json.loads(path.read_text()))
        return out

    def aggregate(self) -> None:
        """Rebuild the tables from the run files, keeping the stored rows of
        every run that has no file (nothing stored is ever dropped)."""
        results = self.results()
        filed = _cells(results)
        kept = {
            name: [
                row
                for run, rows in self._tabled(name).items()
                if run not in filed
                for row in rows
            ]
            for name in ("summary", "curves", "evals")
        }
        if not results and not kept["summary"]:
            return
        rows = list(kept["summary"])
        for r in results:
            s = r["summary"]
            rows.append(
                {
                    "env_id": s["env_id"],
                    "method": s["method"],
                    "seed": s["seed"],
                    "steps": s["steps"],
                    "budget": r.get("budget"),
                    "max_avg_return": s["max_avg_return"],
                    "final_eval_return": s["final_eval_return"],
                    "best_eval_return": s.get("best_eval_return"),
                    "final_lam": s.get("final_lam"),
                    "train_seconds": s.get("train_seconds"),
                    "sps": s.get("sps"),
                }
            )
        write_rows(self.out / "summary.csv", rows)
        curves = kept["curves"] + [
            {
                "env_id": r["summary"]["env_id"],
                "method": r["summary"]["method"],
                "seed": r["summary"]["seed"],
                **c,
            }
            for r in results
            for c in r["curve"]
        ]
        write_rows(self.out / "curves.csv", curves)
        evals = kept["evals"] + [
            {
                "env_id": r["summary"]["env_id"],
                "method": r["summary"]["method"],
                "seed": r["summary"]["seed"],
                **e,
            }
            for r in results
            for e in r["evals"]
        ]
        write_rows(self.out / "evals.csv", evals)
        write_rows(self.out / "table.csv", table(rows))

    def write_provenance(self, command: str) -> None:
        """Write OUT/PROVENANCE.json for the whole folder.

        A folder grown by several commands (other envs, methods or seeds, run
        one after another) keeps each of them in ``sessions``, and keeps the
        fields an earlier writer added (a note, say).  The top level describes
        the folder: the envs, seeds, steps and methods per env of every run it
        holds; ``runs_planned`` counts those runs and the cells this command
        has still to run; ``command``, ``git_commit`` and ``date`` name the
        latest command.
        """
        import gmrl_lite

        path = self.out / "PROVENANCE.json"
        previous = json.loads(path.read_text()) if path.exists() else {}
        now = dt.datetime.now(dt.UTC).isoformat(timespec="seconds")
        if self._session_started is None:
            self._session_started = now
        stored = set(self._tabled("summary")) | _cells(self.results())
        planned = stored | set(self.grid())
        order = [*previous.get("methods", []), *self.methods]

        def rank(method: str) -> tuple[int, str]:  # earlier order first, then a-z
            return (order.index(method) if method in order else len(order), method)

        in_folder = {e for e, _, _ in planned}  # earlier order first, then a-z
        ordered = [*previous.get("envs", []), *self.envs, *sorted(in_folder)]
        envs = [e for e in dict.fromkeys(ordered) if e in in_folder]
        methods_per_env = {
            e: sorted({m for e2, m, _ in planned if e2 == e}, key=rank) for e in envs
        }
        session = {
            "command": command,
            "started": self._session_started,
            "date": now,
            "git_commit": git_commit(),
            "package_version": gmrl_lite.__version__,
            "envs": list(self.envs),
            "methods": list(self.methods),
            "seeds": list(self.seeds),
            "runs_planned": len(self.grid()),
            "runs_done": len(self.done()),
        }
        sessions = list(previous.get("sessions", []))
        if sessions and sessions[-1].get("started") == self._session_started:
            sessions[-1] = session  # the same command, one more run finished
        else:
            sessions.append(session)
        prov = {
            **previous,
            "study": self.name,
            "command": command,
            "budget": self.budget,
            "steps_per_env": {
                **previous.get("steps_per_env", {}),
                **{e: self.steps[e] for e in self.envs},
            },
            "envs": envs,
            "methods": sorted({m for _, m, _ in planned}, key=rank),
            "methods_per_env": methods_per_env,
            "seeds": sorted({s for _, _, s in planned}),
            "overrides": self.overrides,
            "runs_done": len(stored),
            "runs_planned": len(planned),
            "package_version": gmrl_lite.__version__,
            "git_commit": session["git_commit"],
            "date": now,
            "python": sys.version.split()[0],
            "metrics": {
                "max_avg_return": "the paper's metric: maximum over training of the "
                "moving average (last 100 training episodes) of episode returns",
                "final_eval_return": "mean return of 10 (Atari: 3) deterministic "
                "evaluation episodes after training, normalisation frozen",
            },
            "sessions": sessions,
        }
        _write_atomic(path, json.dumps(prov, indent=1))


def table(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per env and method: n, mean ± std, IQM with 95 % bootstrap CI, both metrics."""
    out = []
    keys = sorted({(r["env_id"], r["method"]) for r in rows})
    for env_id, method in keys:
        sel = [r for r in rows if r["env_id"] == env_id and r["method"] == method]
        entry: dict[str, Any] = {"env_id": env_id, "method": method, "n": len(sel)}
        for m in METRICS:
            x = [float(r[m]) for r in sel if r[m] is not None]
            if not x:
                continue
            lo, hi = bootstrap_ci(x)
            entry.update(
                {
                    f"{m}_mean": _round(float(np.mean(x))),
                    f"{m}_std": _round(float(np.std(x, ddof=1)) if len(x) > 1 else 0.0),
                    f"{m}_iqm": _round(iqm(x)),
                    f"{m}_ci_low": _round(lo),
                    f"{m}_ci_high": _round(hi),
                }
            )
        out.append(entry)
    return out


def percent_change(rows: list[dict[str, Any]], metric: str = "max_avg_return"):
    """{env: {method: % change of the mean over WOGM's mean}} (the paper's charts)."""
    out: dict[str, dict[str, float]] = {}
    for env_id in sorted({r["env_id"] for r in rows}):
        base = [
            float(r[metric])
            for r in rows
            if r["env_id"] == env_id and r["method"] == "wogm" and r[metric] is not None
        ]
        if not base or np.mean(base) == 0:
            continue
        b = float(np.mean(base))
        for method in ("m-wgm", "am-wgm"):
            x = [
                float(r[metric])
                for r in rows
                if r["env_id"] == env_id
                and r["method"] == method
                and r[metric] is not None
            ]
            if x:
                out.setdefault(env_id, {})[method] = (
                    100 * (float(np.mean(x)) - b) / abs(b)
                )
    return out


def read_csv(path: Path) -> list[dict[str, Any]]:
    """Rows of a study CSV with numbers parsed (empty cells become None)."""
    rows = []
    with Path(path).open() as f:
        for r in csv.DictReader(f):
            rows.append({k: _parse(v) for k, v in r.items()})
    return rows


def _parse(v: str) -> Any:
    if v == "":
        return None
    try:
        f = float(v)
    except ValueError:
        return v
    return int(f) if f.is_integer() and "." not in v and "e" not in v.lower() else f


def study_main(
    name: str,
    budgets: dict[str, dict[str, Any]],
    default_budget: str,
    argv: list[str] | None,
    doc: str,
) -> int:
    """The shared command line of `python -m gmrl_lite study <name>`."""
    p = argparse.ArgumentParser(
        prog=f"python -m gmrl_lite study {name}", description=doc
    )
    p.add_argument(
        "--budget", default=default_budget, help=f"one of {', '.join(budgets)}"
    )
    p.add_argument("--seeds", type=int, default=None, help="number of seeds (1..n)")
    p.add_argument("--steps", type=int, default=None, help="steps per run (all envs)")
    p.add_argument("--envs", default=None, help="comma list of env ids")
    p.add_argument("--methods", default=None, help="comma list of methods")
    p.add_argument(
        "--workers", type=int, default=1, help="runs at once, one process each"
    )
    p.add_argument("--out", default=None, help=f"results folder (default data/{name})")
    p.add_argument(
        "--runs-dir", default=None, help=f"run folders (default runs/{name})"
    )
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    if args.budget not in budgets:
        print(
            f"error: --budget must be one of {list(budgets)}, got {args.budget!r}",
            file=sys.stderr,
        )
        return 2
    if args.workers < 1:
        print(f"error: --workers must be >= 1, got {args.workers}", file=sys.stderr)
        return 2
    b = budgets[args.budget]
    envs = args.envs.split(",") if args.envs else list(b["envs"])
    methods = args.methods.split(",") if args.methods else list(b["methods"])
    from gmrl_lite.optim import METHODS

    bad = [m for m in methods if m not in METHODS]
    if bad:
        print(
            f"error: --methods must be among {list(METHODS)}, got {bad[0]!r}",
            file=sys.stderr,
        )
        return 2
    from gmrl_lite.envs import check_env_id
    from gmrl_lite.ppo import COURSE_ENVS

    for e in envs:
        try:
            check_env_id(e, COURSE_ENVS)
        except ValueError as err:
            print(f"error: --envs: {err}", file=sys.stderr)
            return 2
    seeds = list(range(1, (args.seeds or b["seeds"]) + 1))
    steps = {
        e: args.steps or b["steps"].get(e, b["steps"].get("*", 100_000)) for e in envs
    }
    import torch

    torch.set_num_threads(1)
    study = Study(
        name,
        envs,
        methods,
        seeds,
        steps,
        # seeds, envs and methods pick cells; only --steps changes a run's budget
        args.budget if not args.steps else f"{args.budget}+steps{args.steps}",
        overrides=b.get("overrides"),
        out=Path(args.out) if args.out else None,
        runs_dir=Path(args.runs_dir) if args.runs_dir else None,
    )
    command = "python -m gmrl_lite study " + " ".join(
        [name, *(sys.argv[1:] if argv is None else argv)]
    )
    try:  # run() checks the folder before it makes or writes anything
        return study.run(
            command, log=lambda m: print(m, flush=True), workers=args.workers
        )
    except StudyFolderError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


# -- the paper's numbers, comparisons, charts ---------------------------------------
PAPER_MUJOCO = {
    "HalfCheetah-v5": {
        "wogm": (3600, 1447),
        "m-wgm": (3744, 1621),
        "am-wgm": (4037, 1785),
    },
    "Ant-v5": {"wogm": (3151, 584), "m-wgm": (3225, 611), "am-wgm": (3183, 758)},
    "Humanoid-v5": {"wogm": (720, 381), "m-wgm": (750, 658), "am-wgm": (893, 1007)},
    "InvertedDoublePendulum-v5": {
        "wogm": (7583, 1151),
        "m-wgm": (8154, 1063),
        "am-wgm": (8364, 959),
    },
}
"""The paper's MuJoCo table (max average reward, mean ± std over 10 seeds)."""
ATARI_CLAIMS = {
    "random": "M-WGM beats WOGM in 4 of the 6 random games, AM-WGM in 5 of 6",
    "hard": "no improvement in the hard games except Solaris, improved drastically",
}


def paper_percent_change() -> dict[str, dict[str, float]]:
    """The paper's MuJoCo percent changes over PPO, from its table."""
    return {
        env: {
            m: 100 * (v[m][0] - v["wogm"][0]) / v["wogm"][0]
            for m in ("m-wgm", "am-wgm")
        }
        for env, v in PAPER_MUJOCO.items()
    }


def verdicts(
    rows: list[dict[str, Any]], metric: str = "max_avg_return"
) -> list[dict[str, Any]]:
    """Per env and GM method, the claim 'GM beats WOGM' judged on our seeds:
    supported (95 % CI of the mean difference above 0), contradicted (below 0),
    or inconclusive."""
    out = []
    for env_id in sorted({r["env_id"] for r in rows}):
        base = [
            r[metric]
            for r in rows
            if r["env_id"] == env_id and r["method"] == "wogm" and r[metric] is not None
        ]
        for method in ("m-wgm", "am-wgm"):
            x = [
                r[metric]
                for r in rows
                if r["env_id"] == env_id
                and r["method"] == method
                and r[metric] is not None
            ]
            if not base or not x:
                continue
            lo, hi = difference_ci(x, base)
            if min(len(x), len(base)) < 2:
                verdict = "too few seeds"
            elif lo == hi == 0:
                verdict = "no difference"
            else:
                verdict = (
                    "supported"
                    if lo > 0
                    else "contradicted"
                    if hi < 0
                    else "inconclusive"
                )
            out.append(
                {
                    "env_id": env_id,
                    "method": method,
                    "metric": metric,
                    "n": min(len(x), len(base)),
                    "difference": float(np.mean(x) - np.mean(base)),
                    "ci_low": lo,
                    "ci_high": hi,
                    "verdict": verdict,
                }
            )
    return out


def plot_percent_change(
    ax, changes: dict[str, dict[str, float]], title: str = ""
) -> None:
    """Grouped bars: % change over WOGM per env, M-WGM and AM-WGM."""
    envs = list(changes)
    x = np.arange(len(envs))
    for k, (method, color) in enumerate(
        (("m-wgm", "tab:blue"), ("am-wgm", "tab:green"))
    ):
        vals = [changes[e].get(method, np.nan) for e in envs]
        ax.bar(x + (k - 0.5) * 0.38, vals, 0.38, label=method, color=color)
    ax.axhline(0, color="black", lw=0.8)
    ax.set_xticks(
        x, [e.split("/")[-1].split("-v")[0] for e in envs], rotation=30, ha="right"
    )
    ax.set_ylabel("% change over WOGM")
    ax.set_title(title)
    ax.legend(fontsize=8)


def frames_to_gif(frames: Sequence[np.ndarray], fps: int = 20) -> bytes:
    """Frames as an animated GIF (Pillow; no ffmpeg needed), for inline display."""
    import io

    from PIL import Image

    images = [Image.fromarray(np.asarray(f, np.uint8)) for f in frames]
    buffer = io.BytesIO()
    images[0].save(
        buffer,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=int(1000 / fps),
        loop=0,
    )
    return buffer.getvalue()
