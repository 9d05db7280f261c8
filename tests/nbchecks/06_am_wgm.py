"""Checks for notebooks/06_am_wgm.ipynb."""

PARAMETERS = {
    "EPISODES": 40,
    "TEST_EPISODES": 4,
    "NUM_ENVS": 2,
    "SEED": 0,
    "LAM": 0.5,
    "ZETA": 0.999,
    "ALPHA": 0.05,
    "ETA_START": 5,
    "ETA_REPEAT": 5,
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
BAD_PARAMETERS = {"ALPHA": -0.1}
BAD_MESSAGE = "parameter ALPHA must be in"


def check(records: dict) -> None:
    final = records["rules_final_lam"]
    # the sign-safe rule loosens the mask whenever the reward rises, whatever its sign
    for history in (
        "rising by +1 per point",
        "rising, negative",
        "crossing zero (rising)",
    ):
        assert final[f"{history} | improvement"] == 0.0
        assert final[f"{history} | paper"] > 0.5  # the pseudo-code tightens it
    assert final["rising ×1.2 per point | paper"] < 0.5  # geometric growth: both loosen
    assert final["falling, negative | improvement"] == 1.0
    assert records["lam_in_unit_interval"] is True
    assert records["m_wgm_lam_constant"] is True
    # λ moves only in steps of α (or less, at the clamp)
    for steps in records["am_lam_steps"].values():
        assert all(0 < s <= records["alpha"] + 1e-9 for s in steps)
    assert records["grid_alphas"] == [0.0001, 0.001, 0.01]
    assert 0 <= records["lam_range_paper_alpha"] <= 0.01
    low, high = records["study_lam_range"]
    assert 0.49 <= low <= high <= 0.51  # the paper's α barely moves λ
    assert len(records["am_verdicts"]) >= 4
