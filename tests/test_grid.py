"""gmrl_lite.results.load_grid: answering sliders from a sweep folder."""

from __future__ import annotations

import json

import matplotlib
import numpy as np
import pandas as pd
import pytest

from gmrl_lite.results import grid_slider, load_grid, plot_points, plot_table

matplotlib.use("Agg")


@pytest.fixture
def folder(tmp_path):
    """A sweep folder: wogm × 3 seeds, m-wgm λ∈{0.25, 0.5} × ζ∈{0.9, 0.99} × 3
    seeds, each with a 3-bin curve whose success is seed/10 + λ."""
    rows, curves = [], []
    points = [("wogm", 0.5, 0.999)] + [
        ("m-wgm", lam, z) for lam in (0.25, 0.5) for z in (0.9, 0.99)
    ]
    for i, (method, lam, zeta) in enumerate(points):
        for seed in range(3):
            key = f"k{i}s{seed}"
            conv = None if (method == "wogm" and seed == 2) else 100 * (seed + 1)
            rows.append(
                {
                    "key": key,
                    "method": method,
                    "lam": lam,
                    "zeta": zeta,
                    "body": "[10, 10]",
                    "seed": seed,
                    "train_converged_episode": conv,
                    "score": seed + 10 * lam,
                }
            )
            for b in (50, 100, 150):
                curves.append(
                    {"key": key, "episode_bin": b, "success": seed / 10 + lam}
                )
    out = tmp_path / "sweeps" / "toy"
    out.mkdir(parents=True)
    pd.DataFrame(rows).to_csv(out / "results.csv", index=False)
    pd.DataFrame(curves).to_csv(out / "curves.csv", index=False)
    grid = [
        {"method": ["wogm"]},
        {"method": ["m-wgm"], "lam": [0.25, 0.5], "zeta": [0.9, 0.99]},
    ]
    (out / "PROVENANCE.json").write_text(json.dumps({"command": "x", "grid": grid}))
    return tmp_path / "sweeps"


def test_a_point_is_chosen_by_its_values_and_the_rest_must_agree(folder):
    grid = load_grid("toy", folder)
    assert grid.fields == ["method", "lam", "zeta", "seed"]
    assert len(grid.runs(method="wogm")) == 3  # λ, ζ: the defaults the runs share
    assert len(grid.runs(method="m-wgm", lam=0.5, zeta=0.9)) == 3
    assert len(grid.runs(method="m-wgm", lam=0.5, zeta=0.9, body=[10, 10])) == 3
    with pytest.raises(ValueError, match=r"choose zeta among \[0.9, 0.99\]"):
        grid.runs(method="m-wgm", lam=0.5)
    with pytest.raises(ValueError, match="no run in the toy grid"):
        grid.runs(method="m-wgm", lam=0.75, zeta=0.9)
    with pytest.raises(ValueError, match="unknown field 'lamda'"):
        grid.runs(lamda=0.5)
    assert grid.values("lam", method="m-wgm") == [0.25, 0.5]


def test_metrics_are_iqm_over_seeds_with_a_ci(folder):
    grid = load_grid("toy", folder)
    m = grid.metric("score", method="m-wgm", lam=0.5, zeta=0.99)
    assert m["iqm"] == pytest.approx(6.0) and m["n"] == 3  # seeds 5, 6, 7
    assert m["low"] <= m["iqm"] <= m["high"]
    # a run that never converged is left out, or counted at `fill`
    assert grid.metric("train_converged_episode", method="wogm")["n"] == 2
    filled = grid.metric("train_converged_episode", fill=3001, method="wogm")
    assert filled["n"] == 3 and filled["iqm"] == pytest.approx((100 + 200 + 3001) / 3)


def test_bands_and_tables(folder):
    grid = load_grid("toy", folder)
    band = grid.band("success", method="m-wgm", lam=0.25, zeta=0.9)
    assert band.episode_bin.tolist() == [50, 100, 150]
    assert np.allclose(band.iqm, 0.25 + 0.1)  # seeds 0.25, 0.35, 0.45
    assert (band.low <= band.iqm).all() and (band.iqm <= band.high).all()
    assert (band.low < band.high).all()
    table = grid.table("score", "lam", "zeta", method="m-wgm")
    assert table.shape == (2, 2)
    assert table.loc[0.9, 0.25] == pytest.approx(3.5)
    fig = plot_table(table, title="t")
    assert fig.axes[0].get_title() == "t"


def test_plots_and_sliders(folder):
    grid = load_grid("toy", folder)
    fig = plot_points(
        grid,
        [dict(method="wogm"), dict(method="m-wgm", lam=0.5, zeta=0.9)],
        ("success",),
        labels=["a", "b"],
    )
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["a", "b"]
    slider = grid_slider("λ", [0.25, 0.5, 1.0], 0.5)
    assert slider.description == "λ" and slider.value == 0.5
    assert [label for label, _ in slider.options] == ["0.25", "0.5", "1"]
    with pytest.raises(ValueError, match="no grid values"):
        grid_slider("λ", [])


def test_a_missing_sweep_names_the_command(tmp_path):
    with pytest.raises(FileNotFoundError, match="sweep sweeps/nothing_grid.toml"):
        load_grid("nothing", tmp_path)


def test_a_field_not_given_is_at_its_default(folder):
    """When a block also set a field (a WOGM at another lr), the runs that
    left it at its default answer for a point that does not name it."""
    out = folder / "toy"
    results = pd.read_csv(out / "results.csv")
    extra = results[results.method == "wogm"].assign(
        key=lambda d: d.key + "lr", lr=0.002, score=-1.0
    )
    results = pd.concat([results.assign(lr=np.nan), extra], ignore_index=True)
    results["set_fields"] = [
        json.dumps(["lr", "method"] if k.endswith("lr") else ["method"])
        for k in results.key
    ]
    results.to_csv(out / "results.csv", index=False)
    prov = json.loads((out / "PROVENANCE.json").read_text())
    prov["grid"].append({"method": ["wogm"], "lr": [0.002]})
    (out / "PROVENANCE.json").write_text(json.dumps(prov))
    grid = load_grid("toy", folder)
    assert grid.runs(method="wogm").lr.isna().all()
    assert (grid.runs(method="wogm", lr=0.002).score == -1.0).all()
