"""scripts/compact_cell_runs.py: a run stored in an older form becomes the
form `cell_records.save` writes, its figures taken from the full old tables,
and nothing changes on a second pass."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gmrl_lite.cell_records import (
    EPISODE_COLUMNS,
    episode_updates,
    parquet_bytes,
    read_table,
    spike_ratio,
)
from gmrl_lite.config import write_json, write_table

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "compact_cell_runs.py"
spec = importlib.util.spec_from_file_location("compact_cell_runs", SCRIPT)
compact_cell_runs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(compact_cell_runs)


def old_run(runs, key="r", n=3000):
    """A run stored in the original form: every episode with every column
    (a shared reward; SCARA delivers the one piece of each episode), per
    training episode the mean and max update, layers per 50 episodes in
    float32; a spike of 3x 4 episodes after each recomputation (first
    success 100, η_repeat 1000)."""
    episode = np.arange(1, n + 1)
    start = np.where(episode < 150, 0, 3)
    episodes = pd.DataFrame({c: np.zeros(n, int) for c in EPISODE_COLUMNS})
    episodes = episodes.assign(
        phase="train",
        episode=episode,
        success=episode >= 100,
        locked=False,
        reward_scara=np.linspace(-50, 50, n),
        lam_scara=0.5,
        lam_six_axis=0.5,
        start_wp1=start,
        wp1=start + 1,
        wp_scara=1,
    )
    episodes["reward_six_axis"] = episodes.reward_scara
    peak = np.ones(n)
    peak[[1104, 2104]] = 3.0
    per_update = pd.DataFrame(
        {
            "episode": np.repeat(np.r_[0, episode], 2),
            "robot": ["scara", "six_axis"] * (n + 1),
            "update_abs_sum": np.repeat(np.r_[1.0, peak], 2),
        }
    )
    updates = episode_updates(per_update)
    folder = runs / key
    folder.mkdir(parents=True)
    write_table(folder / "episodes.parquet", episodes)
    write_table(folder / "updates.parquet", updates)
    layers = pd.DataFrame(
        {
            "episode_bin": [0, 50, 100],
            "robot": "scara",
            "layer": "a",
            "active_mask": [1.0, 0.5, 0.25],
            "mean_momentum": 1.0,
            "active_neuron_share": 1.0,
            "update_abs_sum": [2.0, 4.0, 8.0],
        }
    )
    write_table(folder / "layers.parquet", layers.astype({"active_mask": "float32"}))
    curve = [{"episode_bin": 50, "reward": 1.23456789012, "success": 0.5}]
    config = {"eta_repeat": 1000, "episodes": n}
    write_json(runs / f"{key}.json", {"config": config, "summary": {}, "curve": curve})
    return episodes, updates


def test_compact_run_keeps_the_figures_of_the_full_tables(tmp_path):
    runs = tmp_path / "runs"
    episodes, updates = old_run(runs)
    # from the full tables: the first empty-start success 100, the spikes 3x
    expected = spike_ratio(updates, 100, 1000, 3000)
    assert expected == pytest.approx(3.0)
    assert compact_cell_runs.compact_run(runs, "r") is True
    data = json.loads((runs / "r.json").read_text())
    assert data["summary"] == {
        "first_empty_start_success": 100,
        "spike_ratio": expected,
    }
    assert data["curve"][0]["reward"] == 1.23457
    stored = pd.read_parquet(runs / "r" / "episodes.parquet")
    assert not {"reward_six_axis", "wp_six_axis"} & set(stored)  # both derivable
    restored = read_table(runs / "r", "episodes")
    pd.testing.assert_frame_equal(restored, episodes, check_dtype=False)
    coarse = read_table(runs / "r", "updates")
    assert (coarse.episode % 5 == 0).all() and len(coarse) == 2 * 601
    assert coarse.update_abs_max.max() == 3.0
    layers = read_table(runs / "r", "layers")  # per 100 episodes: bins 0+50, 100
    assert layers.episode_bin.tolist() == [0, 100]
    assert layers.active_mask.tolist() == [0.75, 0.25]
    assert layers.update_abs_sum.tolist() == [3.0, 8.0]
    files = {p: p.read_bytes() for p in runs.rglob("*") if p.is_file()}
    assert compact_cell_runs.compact_study(tmp_path) == (1, 0)  # nothing rewritten
    assert files == {p: p.read_bytes() for p in runs.rglob("*") if p.is_file()}


def test_a_column_that_is_not_derivable_is_kept(tmp_path):
    runs = tmp_path / "runs"
    episodes, _ = old_run(runs)
    episodes.loc[7, "wp_six_axis"] = 1  # SIX_AXIS delivered a piece beyond the count
    (runs / "r" / "episodes.parquet").write_bytes(parquet_bytes(episodes))
    compact_cell_runs.compact_run(runs, "r")
    assert "wp_six_axis" in pd.read_parquet(runs / "r" / "episodes.parquet")
    restored = read_table(runs / "r", "episodes")
    pd.testing.assert_frame_equal(restored, episodes, check_dtype=False)


def test_a_run_without_its_figures_needs_the_old_updates(tmp_path):
    runs = tmp_path / "runs"
    old_run(runs)
    coarse = compact_cell_runs.coarse_updates(
        pd.read_parquet(runs / "r" / "updates.parquet")
    )
    (runs / "r" / "updates.parquet").write_bytes(parquet_bytes(coarse))
    with pytest.raises(ValueError, match="coarse updates but no figures"):
        compact_cell_runs.compact_run(runs, "r")
