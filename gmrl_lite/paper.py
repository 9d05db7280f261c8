"""The paper's numbers and claims, in one place: its learning rates, its
MuJoCo table, its Atari claims, and its robot-cell claims with the detailed
comparisons (setting a against b on one figure) that judge each of them
(`gmrl_lite.cell_study`, `gmrl_lite.results`).

Only plain Python: importing it costs nothing."""

from __future__ import annotations

PAPER_LR = {"wogm": 1e-3, "f-wgm": 2e-3, "u-wgm": 2e-3, "m-wgm": 2e-3, "am-wgm": 2e-3}
"""The robot cell's learning rate per method (GM at twice WOGM's)."""
PAPER_ETA_START = {"f-wgm": "first_success", "u-wgm": "first_success", "am-wgm": 1500}
"""Where the robot cell's η schedule starts per method (an episode, or the
first success)."""

PAPER_MUJOCO = {
    "HalfCheetah-v5": {
        "wogm": (3600, 1447),
        "m-wgm": (3744, 1621),
        "am-wgm": (4037, 1785),
    },
    "Ant-v5": {"wogm": (3151, 584), "m-wgm": (3225, 611), "am-wgm": (3183, 758)},
    "Humanoid-v5": {"wogm": (720, 381), "m-wgm": (750, 658), "am-wgm": (893, 1007)},
    "InvertedDoublePendulum-v5": {
        "wogm": (7583, 1151),
        "m-wgm": (8154, 1063),
        "am-wgm": (8364, 959),
    },
}
"""The paper's MuJoCo table (max average reward, mean ± std over 10 seeds)."""


def paper_percent_change() -> dict[str, dict[str, float]]:
    """The paper's MuJoCo percent changes of M- and AM-WGM over WOGM."""
    return {
        env: {m: 100 * (v[m][0] - v["wogm"][0]) / v["wogm"][0] for m in GM[2:]}
        for env, v in PAPER_MUJOCO.items()
    }


ATARI_CLAIMS = {
    "random": "M-WGM beats WOGM in 4 of the 6 random games, AM-WGM in 5 of 6",
    "hard": "no improvement in the hard games except Solaris, improved drastically",
}

GM = ("f-wgm", "u-wgm", "m-wgm", "am-wgm")
HIGHER = {
    "converged": False,
    "test_reward_scara": True,
    "test_task_time_median": False,
    "spike_ratio": True,
}
"""The figures the robot-cell claims compare, and whether higher is better."""


def _vs(says: str, a: str, b: str, figure: str) -> tuple[str, str, str, str]:
    """A comparison (name, a, b, figure): `says` with a and b filled in."""
    return (says.format(a=a, b=b), a, b, figure)


_FASTER = [_vs("{a} converges faster than {b}", m, "wogm", "converged") for m in GM]
_MORE = "{a} collects more test reward than {b}"
_MORE_THAN_WOGM = [_vs(_MORE, m, "wogm", "test_reward_scara") for m in GM]
_AM_MOST = [_vs(_MORE, "am-wgm", m, "test_reward_scara") for m in GM[:3]]
_TIME = "{a} has a shorter test task time than {b}"
_M_TIME = [
    _vs(_TIME, "m-wgm", b, "test_task_time_median")
    for b in ("wogm", "f-wgm", "u-wgm", "am-wgm")
]
_SPIKES = "{a} shows gradient spikes at mask recomputations (vs {b} at the same points)"
_F_U_SPIKES = [_vs(_SPIKES, m, "wogm", "spike_ratio") for m in ("f-wgm", "u-wgm")]


def _larger(name: str, small: str, big: str) -> list[tuple[str, str, str, str]]:
    """The 2×10 network's setting `small` against the 3×20 one's `big`."""
    says = {
        "test_reward_scara": "collects less test reward",
        "converged": "converges later",
    }
    return [
        _vs(f"{name} {s} on 3×20 than on 2×10", small, big, f) for f, s in says.items()
    ]


_LARGER_WOGM = _larger("wogm", "wogm", "wogm 20x20x20")
_BIG = "with 3×20, {a} collects more test reward than wogm 3×20"
_BIG_BEATS_WOGM = [
    _vs(_BIG, f"m-wgm 20x20x20 λ={lam}", "wogm 20x20x20", "test_reward_scara")
    for lam in (0.5, 0.75)
]

COMPARISONS = [
    *[c for pair in zip(_FASTER, _MORE_THAN_WOGM, strict=True) for c in pair],
    *_AM_MOST,
    *_M_TIME,
    *_F_U_SPIKES,
    *_LARGER_WOGM,
    *_larger("m-wgm λ=0.5", "m-wgm", "m-wgm 20x20x20 λ=0.5"),
    *_BIG_BEATS_WOGM,
]
"""(name, a, b, figure): "setting a is better than b on figure", each
comparison a robot-cell run's summary can judge, in claims.csv's order."""

REPRODUCTION = tuple(
    (claim, [c[0] for c in parts])
    for claim, parts in (
        ("GM methods converge faster than WOGM", _FASTER),
        ("AM-WGM collects the most reward", [_MORE_THAN_WOGM[-1], *_AM_MOST]),
        ("WOGM collects the least reward", _MORE_THAN_WOGM),
        ("M-WGM gives the best task time", _M_TIME),
        ("F-/U-WGM show gradient spikes at mask updates", _F_U_SPIKES),
        ("a larger network (3×20) hurts WOGM", _LARGER_WOGM),
        ("M-WGM beats WOGM on the larger network", _BIG_BEATS_WOGM),
    )
)
"""The paper's robot-cell claims, each with the COMPARISONS that test it."""

PAPER_SAYS = {  # the paper's robot-cell claims (its section 5.1), in its words
    "GM methods converge faster than WOGM": "all GM methods converge faster (fig:jssp_conv)",
    "AM-WGM collects the most reward": "AM-WGM collects the most rewards (fig:rewards)",
    "WOGM collects the least reward": "WOGM collects the least (fig:rewards)",
    "M-WGM gives the best task time": "M-WGM provides the best task completion time (fig:task_time)",
    "F-/U-WGM show gradient spikes at mask updates": "U-WGM's gradients spike where the mask is applied (fig:abs_grads)",
    "a larger network (3×20) hurts WOGM": "WOGM collects considerably less with 3×20 (fig:nn_rew)",
    "M-WGM beats WOGM on the larger network": "M-WGM's drop is substantially less (fig:nn_rew)",
}
