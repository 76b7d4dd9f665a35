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


def _doc_figures():
    sys.path.insert(0, str(ROOT / "scripts"))
    import doc_figures

    return doc_figures


def test_the_figures_of_the_readme_and_task_pages_are_the_cards_and_benchmarks():
    doc_figures = _doc_figures()
    for page, sections in doc_figures.pages().items():
        text = page.read_text()
        assert doc_figures.with_sections(text, page, sections) == text, (
            f"{page.name} is stale: run python scripts/doc_figures.py"
        )


def _outside_generated(text: str) -> str:
    text = re.sub(r"<!-- ([\w-]+):start -->.*?<!-- \1:end -->", "", text, flags=re.S)
    return re.sub(r"```.*?```", "", text, flags=re.S)


MEASURED = re.compile(r"\d+(?:[.,]\d+)? ?(?:%|×|M\b|k\b|min\b|s\b|steps/s)")


def test_the_readme_types_no_measured_figure_by_hand():
    """Rates, ratios, times and step counts in the README come from a generated section; the
    95 % of the success bar is a threshold, not a measurement."""
    text = _outside_generated((ROOT / "README.md").read_text())
    typed = [m.group(0) for m in MEASURED.finditer(text) if m.group(0) != "95 %"]
    assert typed == []


@pytest.mark.parametrize("task", ["flip", "dive", "slalom", "hover", "track"])
def test_a_task_pages_results_are_all_generated(task):
    text = (ROOT / "docs" / f"{task}.md").read_text()
    results = text.split("## Results", 1)[1].split("\n## ", 1)[0]
    assert "<!-- results:start -->" in results
    assert MEASURED.findall(_outside_generated(results)) == []


def _anchors(page: Path) -> set[str]:
    """GitHub's heading anchors: lower case, punctuation dropped, spaces as hyphens."""
    heads = re.findall(r"^#+ (.*)$", re.sub(r"```.*?```", "", page.read_text(), flags=re.S), re.M)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in heads}


def test_every_relative_link_of_the_docs_resolves():
    broken = []
    for page in [*PAGES, *sorted((ROOT / "docs" / "notebook").glob("*.md"))]:
        text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"(https?|mailto):", target):
                continue
            path, _, anchor = target.partition("#")
            linked = (page.parent / path).resolve() if path else page
            if not linked.exists() or (anchor and linked.suffix == ".md" and anchor not in _anchors(linked)):
                broken.append(f"{page.relative_to(ROOT)}: {target}")
    assert broken == []


def test_every_script_and_benchmark_imports_and_answers_help():
    """What stays in benchmarks/, scripts/ and examples/ runs: its imports resolve (its
    dependencies are declared and installed) and its command line parses."""
    scripts = sorted(p for d in ("benchmarks", "scripts", "examples") for p in (ROOT / d).glob("*.py")
                     if not p.name.startswith("_"))  # fmt: skip
    code = (
        "import runpy, sys\n"
        "failed = []\n"
        "for path in sys.argv[1:]:\n"
        "    sys.argv = [path, '--help']\n"
        "    try:\n"
        "        runpy.run_path(path, run_name='__main__')\n"
        "        failed.append(path + ': no --help')\n"
        "    except SystemExit as e:\n"
        "        if e.code not in (0, None):\n"
        "            failed.append(f'{path}: exit {e.code}')\n"
        "    except Exception as e:\n"
        "        failed.append(f'{path}: {type(e).__name__}: {e}')\n"
        "sys.stderr.write(''.join(f'FAILED {f}\\n' for f in failed))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code, *map(str, scripts)], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert [line for line in proc.stderr.splitlines() if line.startswith("FAILED")] == []
    assert len(scripts) >= 20
