"""The library stays "lite": no module over 600 lines (issue 19).  The
total's target (<= 5,500 lines) is not met (8,357 on 2026-12-22:
issue 19 asks which capabilities to drop); the README's module map lists
every module."""

from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "gmrl_lite"


def test_no_module_is_over_600_lines():
    sizes = {p: len(p.read_text().splitlines()) for p in PACKAGE.rglob("*.py")}
    over = {str(p.relative_to(PACKAGE)): n for p, n in sizes.items() if n > 600}
    assert over == {}, f"modules over 600 lines: {over}"


def test_every_module_is_in_the_readme_map():
    readme = (PACKAGE.parent / "README.md").read_text()
    table = readme.split("| module | what it is for |")[1].split("\n\n")[0]
    missing = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        listed = f"`{rel}`" in table or (
            rel.startswith("bench/") and "`bench/`" in table
        )
        if not listed:
            missing.append(rel)
    assert missing == [], f"modules missing from the README's module map: {missing}"
