"""The iteration-level schedule: when masks are due, how AM-WGM moves λ."""

import pytest

from gmrl_lite import schedule
from gmrl_lite.schedule import adapt_lambda, safe_ratio


def group(
    method="am-wgm", lam=0.5, alpha=0.1, eta_start=2, eta_repeat=3, rule="improvement"
):
    g = dict(
        method=method,
        lam=lam,
        alpha=alpha,
        eta_start=eta_start,
        eta_repeat=eta_repeat,
        rule=rule,
    )
    g["gm_state"] = schedule.new_state(eta_start, lam)
    return g


def run(g, rewards, successes=None):
    lams = []
    for i, r in enumerate(rewards):
        schedule.end_iteration(
            g["gm_state"], g, r, bool(successes and successes[i]), 1.0
        )
        lams.append(round(g["gm_state"]["lam"], 10))
    return lams


def test_schedule_points():
    points = [eta for eta in range(0, 15) if schedule.is_point(eta, 2, 3)]
    assert points == [2, 5, 8, 11, 14]
    assert not schedule.is_point(5, None, 3)


def test_mask_due_only_at_points_for_vgm():
    g = group(method="f-wgm", eta_start=2, eta_repeat=3)
    due = []
    for _ in range(9):
        schedule.end_iteration(g["gm_state"], g, None, False, 1.0)
        due.append(g["gm_state"]["mask_due"])
        g["gm_state"]["mask_due"] = False  # the optimizer's step consumes it
    assert due == [False, True, False, False, True, False, False, True, False]


def test_eta_start_zero_is_due_before_any_iteration():
    assert schedule.new_state(0, 0.5)["mask_due"] is True
    assert schedule.new_state(3, 0.5)["mask_due"] is False


def test_first_success_sets_eta_start():
    g = group(method="f-wgm", eta_start="first_success", eta_repeat=2)
    run(g, [None] * 3, [False, False, False])
    assert g["gm_state"]["start"] is None and not g["gm_state"]["mask_due"]
    run(g, [None], [True])
    assert g["gm_state"]["start"] == 4 and g["gm_state"]["mask_due"]
    g["gm_state"]["mask_due"] = False
    run(g, [None, None], [True, False])  # a later success does not move the start
    assert g["gm_state"]["start"] == 4 and g["gm_state"]["mask_due"]  # η = 6 = 4 + 2


def test_safe_ratio_is_finite():
    assert safe_ratio(0.0, 0.0) == 1.0
    assert safe_ratio(2.0, 2.0) == 1.0
    assert safe_ratio(3.0, 0.0) == 3.0 / schedule.RATIO_EPS
    assert safe_ratio(-3.0, 0.0) < 0
    assert safe_ratio(1.0, -2.0) == -0.5


@pytest.mark.parametrize("rule", ["improvement", "paper"])
def test_lambda_is_clamped(rule):
    lam, _ = adapt_lambda(0.05, 1.0, 2.0, 1.0, 0.1, rule)  # worse: λ += α
    assert lam == pytest.approx(0.15)
    lam, _ = adapt_lambda(0.95, 1.0, 2.0, 1.0, 0.1, rule)
    assert lam == 1.0
    lam, _ = adapt_lambda(0.05, 4.0, 2.0, 1.0, 0.1, "improvement")
    assert lam == 0.0


# window means: eta_start=2, eta_repeat=3 → points at η = 2, 5, 8, 11
# each window's mean below is the reward of every iteration in it.
def windows(*means):
    # iterations 1-2 form the first window, then three per window
    out = [means[0]] * 2
    for m in means[1:]:
        out += [m] * 3
    return out


def lam_at_points(rule, means, lam=0.5, alpha=0.1):
    g = group(rule=rule, lam=lam, alpha=alpha)
    lams = run(g, windows(*means))
    return [lams[i] for i in (1, 4, 7, 10, 13)[: len(means)]], g


def test_first_point_only_sets_the_reference():
    lams, g = lam_at_points("paper", [5.0])
    assert lams == [0.5]
    assert g["gm_state"]["r_old"] == 5.0 and g["gm_state"]["phi_old"] == 1.0


def test_window_mean_is_weighted_by_steps():
    g = group(eta_start=2, eta_repeat=1)
    schedule.end_iteration(g["gm_state"], g, 1.0, False, 1.0)
    schedule.end_iteration(g["gm_state"], g, 4.0, False, 3.0)
    assert g["gm_state"]["r_old"] == pytest.approx((1.0 + 12.0) / 4.0)


def test_rising_positive_rewards():
    # improvement: every rise frees weights (λ falls)
    assert lam_at_points("improvement", [1.0, 2.0, 3.0, 4.0])[0] == [0.5, 0.4, 0.3, 0.2]
    # paper: φ = 2, then 1.5, then 1.33: the rate of improvement falls, so
    # after the first rise λ goes back up: a ratio of ratios is second order
    assert lam_at_points("paper", [1.0, 2.0, 3.0, 4.0])[0] == [0.5, 0.4, 0.5, 0.6]


def test_falling_positive_rewards():
    assert lam_at_points("improvement", [4.0, 3.0, 2.0, 1.0])[0] == [0.5, 0.6, 0.7, 0.8]
    # paper: φ = 0.75 < 1 → up; then 0.667/0.75 < 1 → up; 0.5/0.667 < 1 → up
    assert lam_at_points("paper", [4.0, 3.0, 2.0, 1.0])[0] == [0.5, 0.6, 0.7, 0.8]


def test_all_negative_improving_rewards_flip_the_paper_rule():
    # the agent gets better: -10 → -5 → -2.5 → -1.25
    means = [-10.0, -5.0, -2.5, -1.25]
    assert lam_at_points("improvement", means)[0] == [0.5, 0.4, 0.3, 0.2]
    # paper: φ_n = -5/-10 = 0.5 < φ_o = 1 → λ rises although reward improved;
    # then φ stays 0.5 (ratio 1 ≥ 1) → λ falls again
    assert lam_at_points("paper", means)[0] == [0.5, 0.6, 0.5, 0.4]


def test_zero_crossing_rewards():
    means = [-2.0, -1.0, 1.0, 2.0]
    assert lam_at_points("improvement", means)[0] == [0.5, 0.4, 0.3, 0.2]
    # paper: φ = 0.5 (<1: up), φ = -1 (ratio -2 < 1: up), φ = 2 (ratio -2: up)
    assert lam_at_points("paper", means)[0] == [0.5, 0.6, 0.7, 0.8]


def test_all_zero_rewards():
    for rule in ("improvement", "paper"):
        lams, g = lam_at_points(rule, [0.0, 0.0, 0.0, 0.0])
        assert lams == [0.5, 0.4, 0.3, 0.2], rule  # 0 ≥ 0 and 0/0 = 1: "not worse"
        assert g["gm_state"]["lam_updates"] == 3


def test_lambda_stays_in_unit_interval_over_long_runs():
    import random

    rng = random.Random(0)
    for rule in ("improvement", "paper"):
        g = group(rule=rule, lam=0.5, alpha=0.3, eta_start=1, eta_repeat=1)
        for _ in range(500):
            schedule.end_iteration(g["gm_state"], g, rng.uniform(-5, 5), False, 1.0)
            assert 0.0 <= g["gm_state"]["lam"] <= 1.0


def test_am_wgm_needs_rewards():
    g = group()
    with pytest.raises(ValueError, match="mean_reward"):
        run(g, [None, None])


def test_unknown_rule():
    with pytest.raises(ValueError, match="rule must be one of"):
        adapt_lambda(0.5, 1.0, 2.0, 1.0, 0.1, "other")
