"""One reader for the results of a sweep folder (`python -m gmrl_lite sweep`):
select runs, aggregate them per env and method with `gmrl_lite.stats`, and
judge the paper's claims in the robot cell's vocabulary (`stats.verdict`:
reproduced / contradicted / inconclusive).

The PPO studies (sweeps/cartpole_study.toml, mujoco_*.toml, atari_*.toml)
and the tables converted from the old study runner (data/cartpole/,
data/mujoco/, data/mujoco-issue/, data/atari/) share this format, so the
notebooks read every one of them the same way.  The paper's MuJoCo table and
Atari claims live here, once.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from gmrl_lite.stats import bootstrap_ci, difference_ci, iqm, verdict

METRICS = ("max_avg_return", "final_eval_return")
"""max_avg_return: the paper's metric, the maximum over training of the moving
average of the last 100 training-episode returns; final_eval_return: the
deterministic policy after training (10 episodes; Atari: 3)."""
GM = ("m-wgm", "am-wgm")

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


def read(folder: str | Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(results, curves) of a sweep folder: one row per run, and the runs'
    curves by key (a PPO curve: training rows, and evaluation rows with
    `eval_return`), each curve row with its run's env_id, method and seed."""
    from gmrl_lite.sweep import load

    results, curves = load(folder)
    names = [c for c in ("env_id", "method", "seed") if c in results]
    if len(curves) and names:
        curves = curves.merge(results[["key", *names]], on="key", how="left")
    return results, curves


def select(results: pd.DataFrame, **where: Any) -> pd.DataFrame:
    """The runs whose fields equal the given values (a list: any of them)."""
    keep = np.ones(len(results), bool)
    for name, value in where.items():
        values = value if isinstance(value, list | tuple | set) else [value]
        keep &= results[name].isin(list(values)).to_numpy()
    return results[keep]


def _round(v: float) -> float | None:
    return float(f"{v:.6g}") if np.isfinite(v) else None


def _scores(results: pd.DataFrame, metric: str) -> list[float]:
    x = pd.to_numeric(results[metric], errors="coerce").dropna()
    return [float(v) for v in x]


def table(
    results: pd.DataFrame,
    metrics: Sequence[str] = METRICS,
    by: Sequence[str] = ("env_id", "method"),
) -> pd.DataFrame:
    """Per env and method: n, and per metric mean, std, IQM and its 95 %
    bootstrap CI over seeds (6 significant digits)."""
    rows = []
    for values, part in results.groupby(list(by), sort=True):
        entry: dict[str, Any] = {**dict(zip(by, values, strict=True)), "n": len(part)}
        for m in metrics:
            x = _scores(part, m) if m in part else []
            if not x:
                continue
            lo, hi = bootstrap_ci(x)
            std = float(np.std(x, ddof=1)) if len(x) > 1 else 0.0
            entry |= {
                f"{m}_mean": _round(float(np.mean(x))),
                f"{m}_std": _round(std),
                f"{m}_iqm": _round(iqm(x)),
                f"{m}_ci_low": _round(lo),
                f"{m}_ci_high": _round(hi),
            }
        rows.append(entry)
    return pd.DataFrame(rows)


def _by_env(results: pd.DataFrame, metric: str) -> dict[str, dict[str, list[float]]]:
    """{env: {method: scores}} (runs without a score left out)."""
    out: dict[str, dict[str, list[float]]] = {}
    for (env, method), part in results.groupby(["env_id", "method"], sort=True):
        scores = _scores(part, metric)
        if scores:
            out.setdefault(env, {})[method] = scores
    return out


def percent_change(
    results: pd.DataFrame, metric: str = "max_avg_return"
) -> dict[str, dict[str, float]]:
    """{env: {GM method: % change of its mean over WOGM's mean}} (the
    paper's charts); an env whose WOGM mean is 0 or missing has none."""
    out: dict[str, dict[str, float]] = {}
    for env, scores in _by_env(results, metric).items():
        base = float(np.mean(scores.get("wogm", [0.0])))
        if base == 0:
            continue
        for method in GM:
            if method in scores:
                change = 100 * (float(np.mean(scores[method])) - base) / abs(base)
                out.setdefault(env, {})[method] = change
    return out


def paper_percent_change() -> dict[str, dict[str, float]]:
    """The paper's MuJoCo percent changes over WOGM, from its table."""
    return {
        env: {m: 100 * (v[m][0] - v["wogm"][0]) / v["wogm"][0] for m in GM}
        for env, v in PAPER_MUJOCO.items()
    }


def verdicts(results: pd.DataFrame, metric: str = "max_avg_return") -> pd.DataFrame:
    """Per env and GM method, the claim "GM beats WOGM" on our seeds: the 95 %
    bootstrap CI of the difference of means, and `stats.verdict` of it
    (fewer than 2 seeds on either side: inconclusive)."""
    rows = []
    for env, scores in _by_env(results, metric).items():
        base = scores.get("wogm")
        for method in GM:
            x = scores.get(method)
            if not base or not x:
                continue
            lo, hi = difference_ci(x, base)
            n = min(len(x), len(base))
            rows.append(
                {
                    "env_id": env,
                    "method": method,
                    "metric": metric,
                    "n": n,
                    "difference": float(np.mean(x) - np.mean(base)),
                    "ci_low": lo,
                    "ci_high": hi,
                    "verdict": verdict(lo, hi) if n >= 2 else "inconclusive",
                }
            )
    return pd.DataFrame(rows)


__all__ = [
    "ATARI_CLAIMS",
    "METRICS",
    "PAPER_MUJOCO",
    "paper_percent_change",
    "percent_change",
    "read",
    "select",
    "table",
    "verdicts",
]
