"""A robot-cell run's records: the episodes of a batch of runs as they end,
their tables, the headline figures, and what a run folder stores.

A run folder's tables are read back with `read_table` (it restores the
columns a compact folder leaves out); `compact_run` rewrites a run of the
older, larger form into the compact one (scripts/compact_cell_runs.py)."""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from gmrl_lite.config import provenance, to_bytes, write_atomic, write_json, write_table

ROBOTS = ("scara", "six_axis")
EPISODE_COLUMNS = (
    "phase",
    "episode",
    "start_wp1",
    "start_wp2",
    "steps",
    "reward_scara",
    "reward_six_axis",
    "wp1",
    "wp2",
    "wp_scara",
    "wp_six_axis",
    "locked",
    "success",
    "lam_scara",
    "lam_six_axis",
)


@dataclass
class RunResult:
    """What a run recorded, as tidy tables, and its summary."""

    config: Any
    """the run's A2CConfig"""
    episodes: pd.DataFrame
    """one row per episode: phase (train/test), pieces delivered at its start, reward per robot, steps, pieces delivered per type (at the end) and per robot (in it), locked, success, λ"""
    updates: pd.DataFrame
    """one row per update and robot: training episodes done, Σ|M∘u| of the applied update"""
    layers: pd.DataFrame
    """every layer_stats_every updates, per robot and layer: Σ|M∘u|, active weights, mean M_ζ, active neurons"""
    summary: dict[str, Any]
    """headline figures of training and testing"""
    schedule: dict[str, Any]
    """the SCARA optimizer's schedule at the end: λ, η, η_start, counts"""
    networks: dict[str, dict[str, Any]]
    """the trained weights per robot (one run's slice of the batched network)"""


class EpisodeLog:
    """The episodes of S runs, gathered as arrays, one chunk per step, and
    the progress bar that counts them."""

    def __init__(
        self, runs: int, target: int, opt: Any, progress: Any, total: int
    ) -> None:
        from tqdm.auto import tqdm

        self.runs, self.target, self.opt, self.chunks = runs, target, opt, []
        self.report = progress if callable(progress) else None
        quiet = not progress or self.report is not None
        self.bar = tqdm(total=total, unit="ep", disable=quiet)
        self.recent = np.zeros((runs, 100))  # the last 100 training successes per run
        self.updates: list[tuple] = []  # (update, episodes done, run, Σ|M∘u| per robot)
        self.layer_rows: list[tuple] = []  # (update, episodes done, run, layer stats)

    def add(self, phase: str, info: dict, js, runs, index, reward, start) -> np.ndarray:
        """The episodes that ended in cells `js` (of `runs`, numbered `index`);
        returns whether each succeeded."""
        delivered = info["delivered"][js]
        success = (delivered >= self.target).all(1)
        if len(js):
            lam = np.array([st["lam"] for st in self.opt.param_groups[0]["gm_state"]])
            self.chunks.append(
                dict(
                    run=runs,
                    phase=np.full(len(js), phase),
                    episode=index,
                    start=start,
                    steps=info["steps"][js],
                    reward=reward,
                    delivered=delivered,
                    by_robot=info["delivered_by_robot"][js],
                    locked=info["locked"][js],
                    success=success,
                    lam=lam.reshape(-1, 2)[runs],
                )
            )
            if self.report is not None:
                self.report(len(js))
            self.bar.update(len(js))
            if phase == "train" and not self.bar.disable:
                self.recent[runs, index % 100] = success
                rates = self.recent.mean(1)
                self.bar.set_postfix_str(
                    f"success (100 ep) best {rates.max():.2f} worst {rates.min():.2f}",
                    refresh=False,
                )
        return success

    def add_update(
        self, count: int, done: np.ndarray, runs: list[int], layers: bool
    ) -> None:
        """What the optimizer measured in update `count` of `runs` (with
        `done` episodes per run so far); per-layer statistics if `layers`."""
        sums = self.opt.update_abs_sum().sum(1).view(self.runs, 2)
        self.updates += [(count, int(done[s]), s, *sums[s].tolist()) for s in runs]
        if layers:
            stats = self.opt.layer_stats()
            stats = torch.stack([stats[k] for k in LAYER_STATS], -1)
            self.layer_rows += [
                (count, int(done[s]), s, stats[2 * s : 2 * s + 2]) for s in runs
            ]

    def close(self) -> None:
        self.bar.close()

    def results(
        self, configs: list[Any], networks: list[dict], optimum: int | None
    ) -> list[RunResult]:
        """One RunResult per run; `networks[s]`: run s's weights, both robots
        stacked (name → (2, ...))."""
        names = list(networks[0])
        out = []
        for s, episodes in enumerate(self.tables()):
            out.append(
                RunResult(
                    configs[s],
                    episodes,
                    update_table([u for u in self.updates if u[2] == s]),
                    layer_table([row for row in self.layer_rows if row[2] == s], names),
                    {
                        **summarize(episodes, optimum),
                        **schedule_figures(
                            episodes,
                            episode_updates(
                                update_table([u for u in self.updates if u[2] == s])
                            ),
                            configs[s].eta_repeat,
                            configs[s].episodes,
                        ),
                    },
                    dict(self.opt.run_state(2 * s)),
                    {
                        robot: {k: w[i] for k, w in networks[s].items()}
                        for i, robot in enumerate(ROBOTS)
                    },
                )
            )
        return out

    def tables(self) -> list[pd.DataFrame]:
        """One episodes table per run (EPISODE_COLUMNS), in time order."""
        cat = {k: np.concatenate([ch[k] for ch in self.chunks]) for k in self.chunks[0]}
        pairs = {
            "start": ("start_wp1", "start_wp2"),
            "reward": ("reward_scara", "reward_six_axis"),
            "delivered": ("wp1", "wp2"),
            "by_robot": ("wp_scara", "wp_six_axis"),
            "lam": ("lam_scara", "lam_six_axis"),
        }
        columns = {}
        for k, v in cat.items():
            for i, name in enumerate(pairs.get(k, ())):
                columns[name] = v[:, i]
            if k not in pairs:
                columns[k] = v
        df = pd.DataFrame(columns).astype({"steps": "int64", "episode": "int64"})
        by_run = df.pop("run")
        return [
            df[by_run == s].reset_index(drop=True)[list(EPISODE_COLUMNS)]
            for s in range(self.runs)
        ]


def number_episodes(
    cells: np.ndarray, cells_per_run: int, done: np.ndarray, limit: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The episodes that ended at one step in `cells` (sorted; run r owns
    cells r·cells_per_run, ...): kept are those within a run's first `limit`,
    each with its run, its rank among its run's episodes of this step and its
    number (1-based).  Adds them to `done`, the episodes per run so far."""
    runs = cells // cells_per_run
    rank = np.arange(len(cells)) - np.searchsorted(runs, runs)
    index = done[runs] + rank + 1
    keep = index <= limit
    done += np.bincount(runs[keep], minlength=len(done))
    return cells[keep], runs[keep], rank[keep], index[keep]


def update_table(rows: list[tuple]) -> pd.DataFrame:
    """One row per update and robot: episodes done, Σ|M∘u| of the step."""
    a = np.array([(u, e, x, y) for u, e, _, x, y in rows]).reshape(-1, 4)
    return pd.DataFrame(
        {
            "update": np.repeat(a[:, 0], 2).astype(np.int64),
            "episode": np.repeat(a[:, 1], 2).astype(np.int64),
            "robot": np.tile(np.array(ROBOTS), len(a)),
            "update_abs_sum": a[:, 2:].reshape(-1),
        }
    )


def layer_table(rows: list[tuple], names: list[str]) -> pd.DataFrame:
    """Every layer_stats_every updates, per robot and layer: LAYER_STATS."""
    out = []
    for update, episode, _, stats in rows:
        for i, robot in enumerate(ROBOTS):
            for name, values in zip(names, stats[i].tolist(), strict=True):
                out.append((update, episode, robot, name, *values))
    return pd.DataFrame(
        out, columns=["update", "episode", "robot", "layer", *LAYER_STATS]
    )


LAYER_STATS = (
    "update_abs_sum",
    "active_mask",
    "mean_momentum",
    "active_neurons",
    "neurons",
)


def summarize(episodes: pd.DataFrame, optimum: int | None = None) -> dict[str, Any]:
    """Headline figures: first success, convergence, and the test results."""
    out: dict[str, Any] = {}
    train_, test = (episodes[episodes.phase == p] for p in ("train", "test"))
    if len(train_):
        wins = train_.success.to_numpy()
        rate = pd.Series(wins.astype(float)).rolling(100, min_periods=100).mean()
        hit = np.flatnonzero(rate.to_numpy() >= 0.9)
        ep = train_.episode.to_numpy()
        out["train"] = {
            "episodes": int(len(train_)),
            "first_success_episode": int(ep[wins.argmax()]) if wins.any() else None,
            "converged_episode": int(ep[hit[0]]) if len(hit) else None,
            "success_rate_last_500": float(wins[-500:].mean()),
            "reward_last_500": float(train_.reward_scara.to_numpy()[-500:].mean()),
        }
    if len(test):
        ok = test[test.success]
        out["test"] = {
            "episodes": int(len(test)),
            "success_rate": float(test.success.mean()),
            "locked_rate": float(test.locked.mean()),
            "reward_scara": float(test.reward_scara.mean()),
            "reward_six_axis": float(test.reward_six_axis.mean()),
            "task_time_mean": float(ok.steps.mean()) if len(ok) else None,
            "task_time_median": float(ok.steps.median()) if len(ok) else None,
            "wp_per_episode": float((test.wp1 + test.wp2).mean()),
        }
    if optimum is not None:
        out["optimal_task_time"] = optimum
    return out


EMPTY_START = ["phase", "episode", "success", "start_wp1", "start_wp2"]
"""The episode columns `first_empty_start_success` reads."""
UPDATE_BIN = 5
"""Training episodes per row of a compact updates table."""


def episode_updates(updates: pd.DataFrame) -> pd.DataFrame:
    """Per training episode (episodes done) and robot: the mean and max
    Σ|M∘u| of its updates (float16: three digits), the form run folders
    stored before they were compacted."""
    return (
        updates.groupby(["episode", "robot"], sort=True)
        .update_abs_sum.agg(update_abs_sum="mean", update_abs_max="max")
        .reset_index()
        .astype({"update_abs_sum": "float32", "update_abs_max": "float32"})
        .astype({"update_abs_sum": "float16", "update_abs_max": "float16"})
    )


def coarse_updates(per_episode: pd.DataFrame, bin: int = UPDATE_BIN) -> pd.DataFrame:
    """`episode_updates` per `bin` episodes and robot: the mean of the means
    and the max of the maxima; `episode` is the bin's right edge (0 stays 0,
    1..5 -> 5, ...), so bins of any multiple of `bin` (stats.bin_edges) hold
    the same episodes as before.  Coarse tables stay coarse when coarsened."""
    d = per_episode.assign(episode=-(-per_episode.episode // bin) * bin)
    d = d.astype({"update_abs_sum": "float32", "update_abs_max": "float32"})
    out = d.groupby(["episode", "robot"], sort=True).agg(
        update_abs_sum=("update_abs_sum", "mean"),
        update_abs_max=("update_abs_max", "max"),
    )
    return out.reset_index().astype(
        {"update_abs_sum": "float16", "update_abs_max": "float16"}
    )


def first_empty_start_success(episodes: pd.DataFrame) -> int | None:
    """The first training episode that succeeded from an empty start (where
    the schedule of eta_start="first_success" starts), None if none did."""
    ep = episodes[episodes.phase == "train"]
    empty = ep.success & (ep.start_wp1 == 0) & (ep.start_wp2 == 0)
    return int(ep.episode[empty].min()) if empty.any() else None


def spike_ratio(
    updates: pd.DataFrame,
    first_success: int | None,
    eta_repeat: int = 1000,
    episodes: int = 5000,
    before: int = 100,
    after: int = 20,
) -> float | None:
    """How much Σ|M∘u| jumps at the schedule's recomputations: at each point
    p = first success + k·η_repeat (k ≥ 1; at k = 0 the first mask only
    switches on), the largest update in the `after` episodes from p over the
    median update of the `before` episodes up to p, averaged over points.
    For WOGM the same points are a control: no mask changes there.
    `updates`: per episode (`episode_updates`), not a coarse table."""
    if first_success is None or pd.isna(first_success):
        return None
    by_episode = updates.groupby("episode").agg(
        typical=("update_abs_sum", "mean"), peak=("update_abs_max", "max")
    )
    ratios = []
    point = int(first_success) + eta_repeat
    while point + after <= episodes:
        typical = by_episode.typical.loc[point - before : point - 1].median()
        peak = by_episode.peak.loc[point : point + after].max()
        if typical > 0:
            ratios.append(float(peak / typical))
        point += eta_repeat
    return float(sum(ratios) / len(ratios)) if ratios else None


def schedule_figures(
    episodes: pd.DataFrame, per_episode: pd.DataFrame, eta_repeat: int, total: int
) -> dict[str, Any]:
    """The figures a run's summary stores because its compact tables no
    longer give them: the first success from an empty start and the spike
    ratio there (from the full episodes and `episode_updates`)."""
    start = first_empty_start_success(episodes)
    return {
        "first_empty_start_success": start,
        "spike_ratio": spike_ratio(per_episode, start, eta_repeat, total),
    }


def compact_episodes(episodes: pd.DataFrame) -> pd.DataFrame:
    """Every episode in small types; `reward_six_axis` is left out when it
    equals `reward_scara` in every row (a shared reward; `read_table`
    restores it)."""
    ep = episodes.astype(
        {c: "int16" for c in EPISODE_COLUMNS[2:5] + EPISODE_COLUMNS[7:11]}
    )
    ep = ep.astype(
        {
            "episode": "int32",
            "reward_scara": "float32",
            "reward_six_axis": "float32",
            "lam_scara": "float32",
            "lam_six_axis": "float32",
        }
    )
    if ep.reward_six_axis.equals(ep.reward_scara):
        ep = ep.drop(columns="reward_six_axis")
    return ep


def read_table(
    folder: Path, name: str, columns: list[str] | None = None
) -> pd.DataFrame:
    """Table `name` (episodes, updates, layers) of the run folder `folder`,
    with the columns a compact folder leaves out restored: `reward_six_axis`
    as a copy of `reward_scara`.  Every reader of run tables goes through it."""
    import pyarrow.parquet as pq

    path = Path(folder) / f"{name}.parquet"
    if name != "episodes" or "reward_six_axis" in pq.read_schema(path).names:
        return pd.read_parquet(path, columns=columns)
    want = columns and [c for c in columns if c != "reward_six_axis"]
    want = None if columns is None else list(dict.fromkeys([*want, "reward_scara"]))
    ep = pd.read_parquet(path, columns=want)
    at = ep.columns.get_loc("reward_scara") + 1
    ep.insert(at, "reward_six_axis", ep.reward_scara.copy())
    return ep if columns is None else ep[list(columns)]


def compact(result: RunResult, bin_episodes: int = 50) -> dict[str, pd.DataFrame]:
    """The tables a run folder stores (about 100 KB for 5000 + 4000
    episodes): every episode, in small types (`compact_episodes`); per
    UPDATE_BIN training episodes and robot the mean and max Σ|M∘u| of its
    updates (`coarse_updates`, float16: three digits); per `bin_episodes`
    episodes, robot and layer the mean layer measurements (`compact_layers`)."""
    ep = compact_episodes(result.episodes)
    updates = coarse_updates(episode_updates(result.updates))
    la = result.layers.assign(
        episode_bin=result.layers.episode // bin_episodes * bin_episodes,
        active_neuron_share=result.layers.active_neurons / result.layers.neurons,
    )
    cols = ["active_mask", "mean_momentum", "active_neuron_share", "update_abs_sum"]
    layers = la.groupby(["episode_bin", "robot", "layer"], sort=True)[cols].mean()
    return {
        "episodes": ep,
        "updates": updates,
        "layers": compact_layers(layers.reset_index()),
    }


def compact_layers(layers: pd.DataFrame) -> pd.DataFrame:
    """The layer table in small types: the shares (in [0, 1]) as float16
    (three digits), Σ|M∘u| as float32 (it spans 1e-42 to 1e3)."""
    return layers.astype(
        {
            "active_mask": "float16",
            "mean_momentum": "float16",
            "active_neuron_share": "float16",
            "update_abs_sum": "float32",
        }
    )


def write_tables(result: RunResult, out: Path) -> None:
    """The compact tables of a run into the folder `out` (Parquet)."""
    out.mkdir(parents=True, exist_ok=True)
    for name, table in compact(result).items():
        write_table(out / f"{name}.parquet", table)


def save(
    result: RunResult, out: Path, command: list[str] | None = None, seconds: float = 0.0
) -> None:
    """A run folder: config.json, the compact tables (Parquet), networks.pt
    (the trained weights, `torch.load(..., weights_only=True)`) and, last,
    summary.json: a folder without it is unfinished."""
    write_tables(result, out)
    write_json(out / "config.json", dataclasses.asdict(result.config))
    write_atomic(out / "networks.pt", to_bytes(result.networks))
    write_json(
        out / "summary.json",
        {**result.summary, "seconds": seconds, "provenance": provenance(command)},
    )


def round_figures(rows: list[dict[str, Any]], digits: int = 6) -> list[dict[str, Any]]:
    """Curve rows with every float to `digits` significant digits (a run
    file's curve: ints, None and strings kept); rounding again changes nothing."""

    def r(x: Any) -> Any:
        if isinstance(x, float) and math.isfinite(x) and x != 0:
            return float(f"{x:.{digits}g}")
        return x

    return [{k: r(v) for k, v in row.items()} for row in rows]


def _is_coarse(updates: pd.DataFrame) -> bool:
    return bool((updates.episode % UPDATE_BIN == 0).all())


def compact_run(runs: Path, key: str) -> bool:
    """Rewrite the sweep's stored run `key` in `runs` (runs/<key>.json and
    runs/<key>/*.parquet) in the compact form: first, from the full old
    tables, the `schedule_figures` into the JSON's summary (and its curve
    rounded, `round_figures`, one row a line), then episodes without a
    duplicate `reward_six_axis`, `coarse_updates` and `compact_layers`; each
    file written atomically.
    Idempotent: returns whether anything changed."""
    path, folder = Path(runs) / f"{key}.json", Path(runs) / key
    data = json.loads(path.read_text())
    summary, changed = data["summary"], False
    updates = pd.read_parquet(folder / "updates.parquet")
    if not {"first_empty_start_success", "spike_ratio"} <= set(summary):
        if _is_coarse(updates):
            raise ValueError(f"{folder}: coarse updates but no figures in {path.name}")
        episodes = read_table(folder, "episodes", EMPTY_START)
        config = data["config"]
        summary.update(
            schedule_figures(
                episodes, updates, config["eta_repeat"], config["episodes"]
            )
        )
        changed = True
    curve = round_figures(data.get("curve", []))
    if curve != data.get("curve", []):
        data["curve"], changed = curve, True
    if changed:
        write_json(path, data, rows="curve")
    import pyarrow.parquet as pq

    tables = {}  # the tables to rewrite
    if "reward_six_axis" in pq.read_schema(folder / "episodes.parquet").names:
        ep = compact_episodes(pd.read_parquet(folder / "episodes.parquet"))
        if "reward_six_axis" not in ep:
            tables["episodes"] = ep
    if not _is_coarse(updates):
        tables["updates"] = coarse_updates(updates)
    layers = pd.read_parquet(folder / "layers.parquet")
    if (layers.dtypes != compact_layers(layers).dtypes).any():
        tables["layers"] = compact_layers(layers)
    for name, table in tables.items():
        write_table(folder / f"{name}.parquet", table)
    return changed or bool(tables)
