"""Checks for notebooks/08_cartpole_ppo.ipynb."""

PARAMETERS = {"STEPS": 2048, "SEED": 1, "LAM": 0.5, "ZETA": 0.99, "WIDGET_STEPS": 512}
MINIMAL = {"STEPS": 256, "WIDGET_STEPS": 256}  # one PPO iteration: it must still run
BAD_PARAMETERS = {"ZETA": 1.0}
BAD_MESSAGE = "parameter ZETA must be in"


def check(records: dict) -> None:
    # next-step autoreset: exactly the steps after an episode end are dropped
    assert records["invalid_after_every_done"] is True
    assert records["invalid_only_after_done"] is True
    assert 0 < records["reset_steps_share"] < 0.2
    assert records["cartpole_mean_reward_per_valid_step"] == [1.0]
    for m in ("wogm", "m-wgm", "am-wgm"):
        assert records[f"live_{m}_steps"] == 2048
        assert 8 <= records[f"live_{m}_final_eval"] <= 500
    lams = records["live_am_wgm_lams"]
    assert lams[0] == 0.5 and all(b <= a for a, b in zip(lams, lams[1:], strict=False))
    assert records["live_wogm_grad_norm_positive"] is True
    # two positions, one revisit from the cache
    assert records["explorer_renders"] == 2
    assert records["study_runs"] == 0 or set(records["study_methods"]) <= {
        "am-wgm",
        "m-wgm",
        "wogm",
    }
