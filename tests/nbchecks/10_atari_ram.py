"""Checks for notebooks/10_atari_ram.ipynb."""

PARAMETERS = {
    "GAME": "ALE/Gopher-v5",
    "STEPS": 256,
    "SEED": 1,
    "NUM_STEPS": 16,
    "MAX_FRAMES": 600,
}
MINIMAL = {"STEPS": 64, "NUM_STEPS": 4, "MAX_FRAMES": 100}  # the smallest budget
BAD_PARAMETERS = {"GAME": "ALE/Pong-v5"}
BAD_MESSAGE = "parameter GAME must be one of"


def check(records: dict) -> None:
    assert records["ram_shape"] == [64, 128]
    assert 0 < records["ram_bytes_changing"] < 128
    for m in ("wogm", "m-wgm"):
        assert records[f"live_{m}_steps"] == 256
        assert records[f"live_{m}_finite"] is True
    first, last = records["live_mgwm_mean_momentum_first_last"]
    # M_zeta starts at 0 (the paper's Atari setting) and grows
    assert 0 < first < last < 1
    assert records["study_runs"] >= 0
