"""Checks for notebooks/01_gradient_monitoring.ipynb."""

import math

PARAMETERS = {"STEPS": 160, "SNAPSHOT_STEPS": 50, "WIDGET_STEPS": 32, "SEED": 0}
MINIMAL = {
    "ETA_START": 0,
    "ETA_REPEAT": 1,
    "STEPS": 32,
    "SNAPSHOT_STEPS": 1,
    "WIDGET_STEPS": 16,
}  # fmt: skip  (the smallest valid budget)
BAD_PARAMETERS = {"LAM": -1.0}
BAD_MESSAGE = "parameter LAM must be in [0.0, 2.0]"

GM = ("f-wgm", "u-wgm", "m-wgm")
METHODS = ("wogm", *GM)


def check(records: dict) -> None:
    lam = records["lam"]
    assert 0.0 <= lam <= 2.0 and 0.0 <= records["zeta"] < 1.0

    # one layer's mask
    assert 0.0 < records["anatomy_active"] < 1.0
    assert records["anatomy_mu"] > 0
    kept = records["active_vs_lambda"]
    assert kept[0] == 1.0 and kept[-1] < 1.0
    assert all(a >= b for a, b in zip(kept, kept[1:], strict=False))
    # H(0) = 1: nothing masked at λ = 0; a strict step would mask a dead row
    assert records["h0_active_lam0"] == 1.0
    assert abs(records["strict_active_lam0"] - 0.9) < 1e-6

    # four methods side by side
    assert records["all_finite"] is True
    first, final = records["first_test_loss"], records["final_test_loss"]
    assert set(final) == set(METHODS)
    for m in METHODS:
        assert math.isfinite(final[m]) and final[m] < 0.5 * first[m], m
    assert all(final[m] > final["wogm"] for m in GM), final
    update = records["mean_update_abs_sum"]
    assert all(update[m] < update["wogm"] for m in GM), update
    active, final_active = records["min_active"], records["final_active"]
    assert active["wogm"] == final_active["wogm"] == 1.0
    for m in GM:
        assert 0.0 <= active[m] < 1.0 and 0.0 <= final_active[m] <= 1.0, m
    assert final_active["f-wgm"] < 1.0 and final_active["m-wgm"] < 1.0
    assert final_active["u-wgm"] > active["u-wgm"]
    assert all(records["claims"].values()), records["claims"]

    # λ = 0 is Adam, bit for bit
    assert records["lam0_max_abs_diff"] == 0.0
    assert records["lam0_all_active"] is True

    # F-WGM holds λ, U-WGM halves it at each recomputation after the first
    assert records["lam_history_fwgm"] == [lam]
    history = records["lam_history_uwgm"]
    assert len(history) >= 3 and history[0] == lam
    assert all(b == a / 2 for a, b in zip(history, history[1:], strict=False))
    assert records["final_lam"]["u-wgm"] == history[-1]

    # M-WGM's momentum matrix moves far less from step to step than its mask
    assert records["mwgm_jitter_momentum"] < 0.2 * records["mwgm_jitter_fresh"]

    # placement: masking the update freezes, masking the gradient does not
    assert records["update_masked_moved_max"] == 0.0
    assert records["grad_masked_moved_mean"] > 0.5

    assert records["explorer_renders"] == 1
