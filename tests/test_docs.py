"""Every Python snippet in the README and docs runs, as a user would paste it."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SLOW_MARK = "tests/test_hello_world.py runs this block"
"""A snippet that trains for minutes says so on its first line, and runs in the slow tier."""
SNIPPETS = [
    pytest.param(code, id=f"{page.name}:{k}")
    for page in PAGES
    for k, code in enumerate(re.findall(r"```python\n(.*?)```", page.read_text(), re.S))
    if SLOW_MARK not in code
]


@pytest.mark.parametrize("code", SNIPPETS)
def test_snippet_runs(code, tmp_path):
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_there_are_snippets():
    assert len(SNIPPETS) >= 3


def test_the_pareto_tables_of_agility_md_are_the_cards():
    sys.path.insert(0, str(ROOT / "scripts"))
    from pareto_tables import PAGE, updated

    text = PAGE.read_text()
    assert updated(text) == text, "docs/agility.md's Pareto tables are stale: run python scripts/pareto_tables.py"


def test_one_writer_replaces_a_marked_section(tmp_path):
    from agilequad.files import with_section, write_section

    text = "# Page\n\n<!-- t:start -->\nold\n<!-- t:end -->\n\nafter\n"
    assert with_section(text, "t", "new\n") == "# Page\n\n<!-- t:start -->\nnew\n<!-- t:end -->\n\nafter\n"
    assert with_section("# Page\n", "u", "x").endswith("\n\n<!-- u:start -->\nx\n<!-- u:end -->\n")
    with pytest.raises(ValueError, match="no <!-- v:start -->"):
        with_section("# Page\n", "v", "x", append=False)
    page = write_section(tmp_path / "p.md", "t", "body")
    assert page.read_text() == "<!-- t:start -->\nbody\n<!-- t:end -->\n"
