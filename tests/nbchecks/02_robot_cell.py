"""Checks for notebooks/02_robot_cell.ipynb."""

PARAMETERS = {"EPISODES": 40, "ANIMATION_STEPS": 4, "SEED": 0}
MINIMAL = {
    "EPISODES": 1,
    "ANIMATION_STEPS": 1,
}  # the smallest budget: it must still run
BAD_PARAMETERS = {"EPISODES": 0}
BAD_MESSAGE = "parameter EPISODES must be in"


def check(records: dict) -> None:
    assert records["routes"] == {
        "WP1": ["IN1", "S1", "S2", "S3", "OUT"],
        "WP2": ["IN2", "S2", "S3", "S1", "OUT"],
    }
    assert records["locked_states_reached"] == [[1, 1, 2], [1, 2, 2]]
    assert abs(records["locked_reward"] - (-100.1)) < 1e-3
    assert records["animation_frames"] == PARAMETERS["ANIMATION_STEPS"] + 1
    assert records["optimal_task_time"] == 83
    assert records["rule_based_task_time"] == 86
    assert records["random_success_rate"] == 0.0
    assert records["random_locked_rate"] > 0.9
    assert records["random_mean_task_time"] < records["rule_based_task_time"]
