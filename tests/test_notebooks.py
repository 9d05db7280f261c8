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

from gmrl_lite.notebook import RECORD_MIME, read_records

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
    title = "".join(cells[0]["source"])
    assert cells[0]["cell_type"] == "markdown" and title.startswith("# "), (
        f"{nb.name}: the first cell must be the title (a markdown '# ' heading)"
    )
    assert tagged == [1], (
        f"{nb.name}: the parameters cell must come right after the title"
    )
    # papermill reads every parameter (a comment it cannot parse hides one)
    import ast

    from papermill.inspection import inspect_notebook

    source = "".join(cells[1]["source"])
    assigned = [t.id for node in ast.parse(source).body if isinstance(node, ast.Assign)
                for t in node.targets if isinstance(t, ast.Name)]  # fmt: skip
    assert list(inspect_notebook(str(nb))) == assigned, (
        f"{nb.name}: papermill cannot read some parameters of {assigned}; "
        "keep '=' and ';' out of their comments"
    )


def shown_clutter(executed: dict) -> list[str]:
    """What a student would read that is not meant for them: a record that
    carries more than its private MIME type, or a stray value (a cell's last
    expression shown as plain text only)."""
    found = []
    for i, cell in enumerate(executed["cells"]):
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if RECORD_MIME in data and set(data) != {RECORD_MIME}:
                found.append(f"cell {i}: a visible record {sorted(data)}")
            if out["output_type"] == "execute_result" and set(data) == {"text/plain"}:
                text = "".join(data["text/plain"])[:80]
                found.append(f"cell {i}: a stray value {text!r}")
    return found


OUTPUT_WIDTH = 900
"""JupyterLab's output area at its default width, in px: a wider image is
shrunk to it, and its text with it (gmrl_lite.plots.WIDTH)."""


def png_width(b64: str) -> int:
    """The width of a base64 PNG, from its IHDR chunk."""
    import base64
    import struct

    return struct.unpack(">I", base64.b64decode(b64[:32])[16:20])[0]


def too_wide(executed: dict) -> list[str]:
    """The figures a student would see shrunk (wider than the output area)."""
    found = []
    for i, cell in enumerate(executed["cells"]):
        for out in cell.get("outputs", []):
            png = out.get("data", {}).get("image/png")
            if png and png_width("".join(png)) > OUTPUT_WIDTH:
                found.append(f"cell {i}: {png_width(''.join(png))} px wide")
    return found


@pytest.mark.notebook
@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_and_records(nb: Path, tmp_path: Path):
    module = _check_module(nb)
    executed = _execute(nb, tmp_path / nb.name, dict(module.PARAMETERS))
    records = read_records(executed)
    assert records, f"{nb.name} recorded nothing"
    module.check(records)
    clutter = shown_clutter(executed)
    assert not clutter, f"{nb.name} shows the student: {clutter}"
    wide = too_wide(executed)
    assert not wide, f"{nb.name} shows figures shrunk to {OUTPUT_WIDTH} px: {wide}"


@pytest.mark.notebook
@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_at_its_minimal_budget(nb: Path, tmp_path: Path):
    """Any valid parameters run: one episode, one step, one seed (the check
    module's MINIMAL) gives figures that say 'no data', not an exception."""
    module = _check_module(nb)
    minimal = getattr(module, "MINIMAL", None)
    if minimal is None:
        pytest.skip(f"{nb.name} has no budget to shrink")
    executed = _execute(nb, tmp_path / nb.name, {**module.PARAMETERS, **minimal})
    assert read_records(executed), f"{nb.name} at {minimal} recorded nothing"
    assert not shown_clutter(executed)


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
