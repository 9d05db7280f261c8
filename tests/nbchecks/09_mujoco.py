"""Checks for notebooks/09_mujoco.ipynb."""

from pathlib import Path

from gmrl_lite.results import read

DATA = Path(__file__).resolve().parents[2] / "data"

PARAMETERS = {
    "STEPS": 512,
    "SEED": 1,
    "LAM": 0.5,
    "ZETA": 0.99,
    "VIDEO_STEPS": 5,
    "WIDGET_STEPS": 128,
    "NUM_STEPS": 256,
}
MINIMAL = {
    "STEPS": 64,
    "VIDEO_STEPS": 1,
    "WIDGET_STEPS": 64,
    "NUM_STEPS": 8,
}  # the smallest budget
BAD_PARAMETERS = {"VIDEO_STEPS": 0}
BAD_MESSAGE = "parameter VIDEO_STEPS must be in"


def check(records: dict) -> None:
    for m in ("wogm", "m-wgm"):
        assert records[f"live_{m}_steps"] == 512
        # IDP pays ~9.x per upright step; even a random policy stays up a few steps
        assert 0 < records[f"live_{m}_final_eval"] < 9_400
    assert 2 <= records["video_frames"] <= 6
    assert records["video_frame_shape"] == [240, 320, 3]
    assert records["video_not_blank"] is True
    assert records["explorer_renders"] == 1
    # every committed run of each study is in its table (none: no folder)
    for key, name in (("study_runs", "mujoco"), ("study_runs_issue", "mujoco-issue")):
        folder = DATA / name
        expected = len(read(folder)[0]) if (folder / "results.csv").exists() else 0
        assert records[key] == expected, (key, records[key], expected)
    assert abs(records["paper_percent_change_idp_am"] - 10.3) < 0.05
    assert records["controlled_runs"] == len(read(DATA / "halfcheetah_confounds")[0])
