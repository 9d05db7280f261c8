"""When masks are made and how λ changes: the iteration-level half of GM.

The optimizer step knows nothing of episodes (SPEC §1.6). The trainer tells
the optimizer that an iteration (an episode, a rollout) ended; the functions
here turn that into a schedule.  The schedule's state is a plain dict per run
(λ, η and the rest), kept in each param group (`group["gm_state"]`, a list of
one dict per run), so `state_dict()` carries it.

η counts finished iterations: it is 0 before the first one ends.  An
iteration η is a *schedule point* when η ≥ η_start and
(η − η_start) mod η_repeat = 0 (Algorithm 1 prints `η_repeat % η == 0`: a
typo for this schedule, SPEC §1.5).

- F-WGM / U-WGM: at a schedule point the mask is due; the next optimizer step
  recomputes it, and every step applies the last mask (none before the first
  point). U-WGM halves λ at each recomputation after the first.
- AM-WGM: at a schedule point λ adapts to R_n, the mean reward per step over
  the iterations since the previous point; see `adapt_lambda`.
- `eta_start="first_success"`: the first iteration reported successful
  becomes η_start (the paper's suggestion for automating it).
"""

from __future__ import annotations

RULES = ("improvement", "paper")
RATIO_EPS = 1e-12


def new_state(eta_start: int | str, lam: float) -> dict:
    """The schedule state of one run before any iteration ended."""
    start = None if eta_start == "first_success" else int(eta_start)
    counts = dict(eta=0, recomputations=0, lam_updates=0)
    window = dict(window_reward=0.0, window_steps=0.0, r_old=None, phi_old=None)
    return dict(lam=float(lam), start=start, mask_due=start == 0, **counts, **window)


def is_point(eta: int, start: int | None, repeat: int) -> bool:
    """Whether iteration count `eta` is a schedule point."""
    return start is not None and eta >= start and (eta - start) % repeat == 0


def safe_ratio(a: float, b: float) -> float:
    """a / b, guarded: equal values give 1 (so 0/0 = 1) and a zero divisor
    becomes RATIO_EPS, so the result is always finite for finite inputs."""
    if a == b:
        return 1.0
    return a / (b if b != 0 else RATIO_EPS)


def adapt_lambda(
    lam: float, r_new: float, r_old: float, phi_old: float, alpha: float, rule: str
) -> tuple[float, float]:
    """One AM-WGM update of λ; returns (λ, φ_new).

    rule="paper" (Algorithm 2): φ_n = R_n/R_o; λ −= α if φ_n/φ_o ≥ 1, else
    λ += α.  A ratio of ratios: with negative rewards, or rewards that cross
    zero, it no longer means "the reward improved" (−5 after −10 gives
    φ_n = 0.5), so it can tighten the mask while the agent gets better.
    rule="improvement" (the paper's prose, sign-safe): λ −= α if R_n ≥ R_o,
    else λ += α.  Either way λ is clamped to [0, 1].
    """
    phi_new = safe_ratio(r_new, r_old)
    if rule == "paper":
        improved = safe_ratio(phi_new, phi_old) >= 1.0
    elif rule == "improvement":
        improved = r_new >= r_old
    else:
        raise ValueError(f"rule must be one of {RULES}, got {rule!r}")
    lam = lam - alpha if improved else lam + alpha
    return min(max(lam, 0.0), 1.0), phi_new


def end_iteration(
    st: dict, group: dict, mean_reward: float | None, success: bool, steps: float
) -> None:
    """Advance the schedule `st` of one run, with the hyperparameters of its
    param group, by one finished iteration."""
    method = group["method"]
    st["eta"] += 1
    if mean_reward is not None:
        st["window_reward"] += float(mean_reward) * steps
        st["window_steps"] += steps
    if st["start"] is None and success:
        st["start"] = st["eta"]
    if not is_point(st["eta"], st["start"], group["eta_repeat"]):
        return
    if method in ("f-wgm", "u-wgm"):
        st["mask_due"] = True
    elif method == "am-wgm":
        if st["window_steps"] == 0:
            raise ValueError(
                "am-wgm needs the mean reward of each iteration: "
                "call end_iteration(mean_reward=...)"
            )
        r_new = st["window_reward"] / st["window_steps"]
        st["window_reward"], st["window_steps"] = 0.0, 0.0
        if st["r_old"] is None:  # the first point only sets the reference
            st["r_old"], st["phi_old"] = r_new, 1.0
            return
        old, alpha, rule = st["r_old"], group["alpha"], group["rule"]
        st["lam"], st["phi_old"] = adapt_lambda(
            st["lam"], r_new, old, st["phi_old"], alpha, rule
        )
        st["r_old"] = r_new
        st["lam_updates"] += 1
