"""Every notebook under notebooks/ is a test.

For each notebook `notebooks/NAME.ipynb` there is a check module
`tests/nbchecks/NAME.py` with
  PARAMETERS      small CI budgets injected by papermill,
  check(records)  assertions on what the notebook recorded (gmrl_lite.notebook.record),
  BAD_PARAMETERS  (optional) parameters that must stop the notebook,
  BAD_MESSAGE     (optional) a text the error must contain.
A notebook without a check module, with committed outputs, or without a cell
tagged `parameters` fails.
"""

from __future__ import annotations

import importlib.util
import json
import os
from pathlib import Path

import pytest

from gmrl_lite.notebook import read_records

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
CHECKS = Path(__file__).parent / "nbchecks"


def _check_module(nb: Path):
    path = CHECKS / f"{nb.stem}.py"
    if not path.exists():
        pytest.fail(f"{nb.name} has no check module {path.relative_to(ROOT)}")
    spec = importlib.util.spec_from_file_location(f"nbcheck_{nb.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _execute(nb: Path, out: Path, parameters: dict) -> dict:
    import papermill

    os.environ.setdefault("MPLBACKEND", "agg")
    papermill.execute_notebook(
        str(nb),
        str(out),
        parameters=parameters,
        kernel_name="python3",
        cwd=str(nb.parent),
        progress_bar=False,
        request_save_on_cell_execute=False,
    )
    return json.loads(out.read_text())


def test_there_are_notebooks():
    assert NOTEBOOKS, "no notebooks found under notebooks/"


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_stripped_and_parameterised(nb: Path):
    cells = json.loads(nb.read_text())["cells"]
    with_outputs = [
        i for i, c in enumerate(cells) if c["cell_type"] == "code" and c.get("outputs")
    ]
    assert not with_outputs, (
        f"{nb.name}: cells {with_outputs} carry outputs; strip them"
    )
    counts = [c.get("execution_count") for c in cells if c["cell_type"] == "code"]
    assert all(n is None for n in counts), f"{nb.name}: execution counts are committed"
    tagged = [
        i
        for i, c in enumerate(cells)
        if "parameters" in c.get("metadata", {}).get("tags", [])
    ]
    assert tagged, f"{nb.name}: no cell tagged 'parameters'"
    first_code = next(i for i, c in enumerate(cells) if c["cell_type"] == "code")
    assert tagged[0] == first_code, (
        f"{nb.name}: the parameters cell must be the first code cell"
    )


@pytest.mark.notebook
@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_and_records(nb: Path, tmp_path: Path):
    module = _check_module(nb)
    executed = _execute(nb, tmp_path / nb.name, dict(module.PARAMETERS))
    records = read_records(executed)
    assert records, f"{nb.name} recorded nothing"
    module.check(records)


@pytest.mark.notebook
@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_rejects_bad_parameter(nb: Path, tmp_path: Path):
    import papermill

    module = _check_module(nb)
    bad = getattr(module, "BAD_PARAMETERS", None)
    if bad is None:
        pytest.skip(f"{nb.name} takes no parameter that can be out of range")
    with pytest.raises(papermill.PapermillExecutionError) as err:
        _execute(nb, tmp_path / nb.name, {**module.PARAMETERS, **bad})
    assert module.BAD_MESSAGE in str(err.value), str(err.value)[-2000:]
