"""Checks for notebooks/11_hyperparameter_study.ipynb."""

PARAMETERS = {"LIVE_EPISODES": 6, "LIVE_SEEDS": 1, "WORKERS": 1}
MINIMAL = {
    "LIVE_EPISODES": 1,
    "LIVE_SEEDS": 1,
}  # the smallest budget: it must still run
BAD_PARAMETERS = {"WORKERS": 0}
BAD_MESSAGE = "parameter WORKERS must be in"


def check(records: dict) -> None:
    # the live sweep: every planned run once, and a rerun makes none anew
    assert records["live_runs"] == records["live_planned"] == 4
    assert records["live_rerun_rows"] == 4
    assert records["live_keys_unique"] is True
    assert records["robot_heat_shape"] == [4, 5]
    zeta, lam = records["robot_best"]
    assert zeta in (0.9, 0.99, 0.999, 0.9999) and lam in (0.1, 0.25, 0.5, 0.75, 1.0)
    assert records["cartpole_heat_shape"] == [3, 4]
    assert 0 < records["cartpole_max"] <= 500
    for p, low, high in records["poi"].values():
        assert 0 <= low <= p <= high <= 1
    assert records["tasks"] == [
        "CartPole-v1",
        "HalfCheetah-v5",
        "InvertedDoublePendulum-v5",
        "robot cell",
    ]
    assert set(records["aggregate_iqm"]) == {"wogm", "m-wgm", "am-wgm"}
    assert all(0 <= v <= 1 for v in records["aggregate_iqm"].values())
    assert records["profile_monotone"] is True
    for p, low, high in records["poi_tasks"].values():
        assert 0 <= low <= p <= high <= 1
