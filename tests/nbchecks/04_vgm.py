"""Checks for notebooks/04_vgm.ipynb."""

PARAMETERS = {
    "EPISODES": 40,
    "TEST_EPISODES": 4,
    "NUM_ENVS": 2,
    "SEED": 0,
    "LAM": 0.5,
    "ETA_START": 5,
    "ETA_REPEAT": 10,
    "LIVE_EPISODES": 4,
    "LIVE_SEEDS": 2,
}
MINIMAL = {
    "EPISODES": 1,
    "TEST_EPISODES": 1,
    "NUM_ENVS": 1,
    "ETA_START": 0,
    "ETA_REPEAT": 1,
    "LIVE_EPISODES": 1,
    "LIVE_SEEDS": 1,
}  # the smallest budget: it must still run
BAD_PARAMETERS = {"ETA_REPEAT": 0}
BAD_MESSAGE = "parameter ETA_REPEAT must be in"


def check(records: dict) -> None:
    assert records["train_episodes"] == {"wogm": 40, "f-wgm": 40, "u-wgm": 40}
    # F-WGM holds λ; U-WGM halves it at every recomputation after the first
    assert records["f_lams"] == [records["lam"]]
    assert records["u_points"] == [5, 15, 25, 35]
    assert records["u_lams"] == [0.0625, 0.125, 0.25, 0.5]
    assert records["update_finite"] is True
    # the committed grid and study
    assert records["grid_lams"] == [0.1, 0.25, 0.5, 0.75, 1.0]
    assert records["grid_etas"] == [250, 1000]
    assert records["grid_seeds"] == 5  # the spec's seeds
    assert records["heat_shape"] == [2, 5]
    assert set(records["spike_verdicts"]) <= {
        "reproduced",
        "inconclusive",
        "contradicted",
    }
    assert len(records["spike_verdicts"]) == 2
    assert len(records["convergence_verdicts"]) == 2
