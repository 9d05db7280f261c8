"""A robot-cell run's records: the episodes of a batch of runs as they end,
their tables, the headline figures, and what a run folder stores.

A run folder stores compact tables (with the sweep's JSON about 80 KB for
5000 + 4000 episodes); `read_table` reads them back, restoring the columns
they leave out.  scripts/compact_cell_runs.py rewrites runs stored in older
forms into this one."""

from __future__ import annotations

import dataclasses
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from gmrl_lite.config import provenance, to_bytes, write_atomic, write_json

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
LAYER_STATS = (
    "update_abs_sum",
    "active_mask",
    "mean_momentum",
    "active_neurons",
    "neurons",
)
UPDATE_BIN = 5
"""Training episodes per row of a stored updates table."""
LAYER_BIN = 100
"""Training episodes per row of a stored layers table."""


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
        self, runs: int, target: int, opt: Any, progress: Any, total: int, desc: str
    ) -> None:
        from tqdm.auto import tqdm

        self.runs, self.target, self.opt, self.chunks = runs, target, opt, []
        self.report = progress if callable(progress) else None
        quiet = not progress or self.report is not None
        desc = desc.replace("-", "\u2011").replace(" ", "\u00a0")  # kept on one line
        self.bar = tqdm(total=total, unit="ep", disable=quiet, desc=desc)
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
            c = configs[s]
            updates = update_table([u for u in self.updates if u[2] == s])
            per_episode = episode_updates(updates)
            summary = {
                **summarize(episodes, optimum),
                **schedule_figures(episodes, per_episode, c.eta_repeat, c.episodes),
            }
            layers = layer_table([u for u in self.layer_rows if u[2] == s], names)
            weights = {
                robot: {k: w[i] for k, w in networks[s].items()}
                for i, robot in enumerate(ROBOTS)
            }
            schedule = dict(self.opt.run_state(2 * s))
            out.append(
                RunResult(c, episodes, updates, layers, summary, schedule, weights)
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


# -- what a run folder stores ------------------------------------------------


def derived_columns(episodes: pd.DataFrame) -> dict[str, pd.Series]:
    """The episode columns the others give where the cell allows it, and so
    a stored table may leave out: `reward_six_axis` (a shared reward) and
    `wp_six_axis` (the pieces delivered in the episode less SCARA's)."""
    ep = episodes
    return {
        "reward_six_axis": ep.reward_scara,
        "wp_six_axis": ep.wp1 + ep.wp2 - ep.start_wp1 - ep.start_wp2 - ep.wp_scara,
    }


def compact_episodes(episodes: pd.DataFrame) -> pd.DataFrame:
    """Every episode in small types, without the `derived_columns` that
    equal their derivation in every row (`read_table` restores them)."""
    small = EPISODE_COLUMNS[2:5] + EPISODE_COLUMNS[7:11]
    ep = episodes.astype({c: "int16" for c in small} | {"episode": "int32"})
    ep = ep.astype({c: "float32" for c in ep if c.startswith(("reward", "lam"))})
    same = [c for c, v in derived_columns(ep).items() if np.array_equal(ep[c], v)]
    return ep.drop(columns=same)


def coarse_updates(updates: pd.DataFrame, bin: int = UPDATE_BIN) -> pd.DataFrame:
    """`episode_updates` per `bin` episodes and robot: the mean of the means
    and the max of the maxima; `episode` is the bin's right edge (0 stays 0,
    1..5 -> 5, ...), so bins of any multiple of `bin` (stats.bin_edges) hold
    the same episodes as before.  Coarse tables stay coarse when coarsened."""
    d = updates.assign(episode=-(-updates.episode // bin) * bin)
    d = d.astype({"update_abs_sum": "float32", "update_abs_max": "float32"})
    out = d.groupby(["episode", "robot"], sort=True).agg(
        update_abs_sum=("update_abs_sum", "mean"),
        update_abs_max=("update_abs_max", "max"),
    )
    return out.reset_index().astype(
        {"update_abs_sum": "float16", "update_abs_max": "float16"}
    )


def coarse_layers(layers: pd.DataFrame, bin: int = LAYER_BIN) -> pd.DataFrame:
    """Per `bin` training episodes (`episode_bin`: the bin's start), robot
    and layer, the mean of active_mask, mean_momentum, active_neuron_share
    (float16: shares, three digits) and update_abs_sum (float32: it spans
    1e-42 to 1e3).  From a `layer_table` or a stored, finer-binned one
    (the mean of its bins); a stored table stays as it is."""
    if "episode_bin" not in layers:
        share = layers.active_neurons / layers.neurons
        layers = layers.assign(episode_bin=layers.episode, active_neuron_share=share)
    shares = ["active_mask", "mean_momentum", "active_neuron_share"]
    d = layers.astype(dict.fromkeys([*shares, "update_abs_sum"], "float64"))
    d = d.assign(episode_bin=d.episode_bin // bin * bin)
    out = d.groupby(["episode_bin", "robot", "layer"], sort=True)
    out = out[[*shares, "update_abs_sum"]].mean().reset_index()
    return out.astype(dict.fromkeys(shares, "float16") | {"update_abs_sum": "float32"})


def parquet_bytes(table: pd.DataFrame) -> bytes:
    """`table` as Parquet in its smallest lossless form we found (a third of
    pandas' default): no pandas schema (its dtypes survive without), no
    statistics, zstd level 19; the episode columns delta-coded, every other
    number byte-split, strings and booleans dictionary-coded."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrow = pa.Table.from_pandas(table, preserve_index=False)
    numbers = [c for c in table if table[c].dtype.kind in "iuf"]
    encoding = {
        c: "DELTA_BINARY_PACKED" if c.startswith("episode") else "BYTE_STREAM_SPLIT"
        for c in numbers
    }
    buf = io.BytesIO()
    pq.write_table(
        arrow.replace_schema_metadata(None),
        buf,
        compression="zstd",
        compression_level=19,
        use_dictionary=[c for c in table if c not in encoding],
        column_encoding=encoding,
        write_statistics=False,
        store_schema=False,
    )
    return buf.getvalue()


def write_tables(result: RunResult, out: Path) -> None:
    """The tables a run folder stores, each written atomically into the
    folder `out` (`parquet_bytes`): every episode (`compact_episodes`); per
    UPDATE_BIN training episodes and robot the mean and max Σ|M∘u| of its
    updates (`coarse_updates`); per LAYER_BIN episodes, robot and layer the
    mean layer measurements (`coarse_layers`)."""
    tables = {
        "episodes": compact_episodes(result.episodes),
        "updates": coarse_updates(episode_updates(result.updates)),
        "layers": coarse_layers(result.layers),
    }
    for name, table in tables.items():
        write_atomic(Path(out) / f"{name}.parquet", parquet_bytes(table))


def read_table(
    folder: Path, name: str, columns: list[str] | None = None
) -> pd.DataFrame:
    """Table `name` (episodes, updates, layers) of the run folder `folder`,
    episodes with the `derived_columns` a folder leaves out restored.  Every
    reader of run tables goes through it."""
    table = pd.read_parquet(Path(folder) / f"{name}.parquet")
    if name == "episodes":
        missing = {c: v for c, v in derived_columns(table).items() if c not in table}
        table = table.assign(**missing)[list(EPISODE_COLUMNS)]
    return table if columns is None else table[list(columns)]


def save(
    result: RunResult, out: Path, command: list[str] | None = None, seconds: float = 0.0
) -> None:
    """A run folder: config.json, the stored tables (Parquet), networks.pt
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
