"""Checks for notebooks/07_network_size.ipynb."""

PARAMETERS = {
    "EPISODES": 40,
    "TEST_EPISODES": 4,
    "NUM_ENVS": 2,
    "SEED": 0,
    "LAM": 0.5,
    "LIVE_EPISODES": 4,
    "LIVE_SEEDS": 2,
}
MINIMAL = {
    "EPISODES": 1,
    "TEST_EPISODES": 1,
    "NUM_ENVS": 1,
    "LIVE_EPISODES": 1,
    "LIVE_SEEDS": 1,
}  # the smallest budget: it must still run
BAD_PARAMETERS = {"LAM": -1}
BAD_MESSAGE = "parameter LAM must be in"


def check(records: dict) -> None:
    small, large = records["parameters"]["2×10"], records["parameters"]["3×20"]
    assert 3 * small < large < 6 * small
    assert records["train_episodes"] == [40, 40, 40]
    assert records["large_layers"] == 3 + 4 + 4  # body 3; each head 3 hidden + output
    assert all(0 <= m <= 1 for m in records["large_momentum"])
    assert records["grid_lams_large"] == [0.25, 0.5, 0.75, 1.0]
    assert all(1 <= v <= 3001 for v in records["grid_converged"].values())
    verdicts = records["reproduction"]
    assert len(verdicts) == 7
    assert set(verdicts.values()) <= {
        "reproduced",
        "partly",
        "not reproduced",
        "contradicted",
        "not tested",
    }
    # the same claims with the learning rate controlled (data/robot_cell_confounds)
    controlled = records["controlled"]
    assert list(controlled) == list(verdicts)
    assert set(controlled.values()) <= {
        "reproduced",
        "partly",
        "not reproduced",
        "contradicted",
        "not tested",
        "not controlled",
        "depends on the learning rate",
    }
    # the comparisons behind each view's verdicts: the same ones in each view
    views = records["views"]
    assert set(views) == {
        "the paper's single cell",
        "every method at lr 1e-3",
        "every method at lr 2e-3",
    }
    assert len(set(views.values())) == 1 and min(views.values()) > 0
