"""Checks for notebooks/00_start_here.ipynb."""

from pathlib import Path

NOTEBOOKS = Path(__file__).resolve().parents[2] / "notebooks"
DATA = Path(__file__).resolve().parents[2] / "data"

PARAMETERS = {"notebooks_dir": ".", "data_dir": "../data"}
BAD_PARAMETERS = {"notebooks_dir": "no/such/folder"}
BAD_MESSAGE = "parameter notebooks_dir must be an existing folder"


def check(records: dict) -> None:
    # the map covers the whole course, in order
    assert records["map_numbers"] == [f"{n:02d}" for n in range(12)]
    # it lists exactly the course notebooks that are here, itself included
    present = records["present"]
    assert "00_start_here.ipynb" in present
    assert present == sorted(present)
    assert all((NOTEBOOKS / name).exists() for name in present), present
    assert set(present) == {p.name for p in NOTEBOOKS.glob("[0-9][0-9]_*.ipynb")}
    # every study committed under data/ is listed with the command that made it
    studies = records["studies"]
    assert {s["study"] for s in studies} == {
        p.parent.relative_to(DATA).as_posix()
        for p in [
            *DATA.glob("*/PROVENANCE.json"),
            *DATA.glob("sweeps/*/PROVENANCE.json"),
        ]
    }
    assert all(s["command"].startswith("python -m gmrl_lite") for s in studies), studies
