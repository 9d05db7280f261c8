"""Checks for notebooks/05_m_wgm.ipynb."""

PARAMETERS = {
    "EPISODES": 40,
    "TEST_EPISODES": 4,
    "NUM_ENVS": 2,
    "SEED": 0,
    "LAM": 0.5,
    "ZETA_FAST": 0.9,
    "ZETA_SLOW": 0.999,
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
BAD_PARAMETERS = {"ZETA_FAST": 1.0}
BAD_MESSAGE = "parameter ZETA_FAST must be in"


def check(records: dict) -> None:
    assert records["train_episodes"] == [40, 40, 40]
    assert records["momentum_in_unit_interval"] is True
    # a short memory follows the masks down; the long one is still near its start (1)
    assert records["momentum_fast"] < records["momentum_slow"] <= 1.0
    assert records["momentum_slow"] > 0.9
    assert all(v >= 0 for v in records["spread"].values())
    assert records["grid_lams"] == [0.1, 0.25, 0.5, 0.75, 1.0]
    assert records["grid_zetas"] == [0.9, 0.99, 0.999, 0.9999]
    assert records["heat_shape"] == [4, 5]
    cv = records["cv_iqm"]
    assert set(cv) == {"wogm", "f-wgm", "u-wgm", "m-wgm", "am-wgm"}
    assert all(0 < v < 10 for v in cv.values())
    verdicts = records["m_wgm_verdicts"]
    assert len(verdicts) == 4  # converges, reward, task time against wogm; vs u-wgm
    assert verdicts["m-wgm has a shorter test task time than u-wgm"] in (
        "reproduced",
        "inconclusive",
        "contradicted",
    )
