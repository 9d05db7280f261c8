"""Checks for notebooks/03_a2c_without_gm.ipynb."""

PARAMETERS = {"EPISODES": 40, "TEST_EPISODES": 8, "NUM_ENVS": 4, "SEED": 0}
MINIMAL = {
    "EPISODES": 1,
    "TEST_EPISODES": 1,
    "NUM_ENVS": 1,
}  # the smallest budget: it must still run
BAD_PARAMETERS = {"EPISODES": 0}
BAD_MESSAGE = "parameter EPISODES must be in"


def check(records: dict) -> None:
    assert records["optimal_task_time"] == 83
    assert records["optimal_task_time"] <= records["rule_based_task_time"] < 120
    assert records["train_episodes"] == PARAMETERS["EPISODES"]
    assert records["test_episodes"] == PARAMETERS["TEST_EPISODES"]
    assert 0.0 <= records["test_success_rate"] <= 1.0
    assert 0.0 <= records["test_locked_rate"] <= 1.0
    assert records["test_success_rate"] + records["test_locked_rate"] <= 1.0 + 1e-9
    fastest = records["test_task_times_min"]
    assert (
        fastest is None or fastest >= records["optimal_task_time"]
    )  # nobody beats the optimum
    assert records["train_rewards_finite"] is True
    assert records["study_wogm_seeds"] >= 0
    assert records.get("study_optimum", 83) == 83
