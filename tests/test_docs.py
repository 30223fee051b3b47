"""The user's documents: the README's Python example runs as written, and README.md and
docs/*.md point only to files that exist in the project (issue 15.11)."""

from __future__ import annotations

import re
import runpy
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCUMENTS = ("README.md", "docs/DESIGN.md", "docs/RESEARCH.md", "docs/ARCHITECTURE.md")
#: Folders a command creates (outputs), not files of the project.
OUTPUT_FOLDERS = ("runs/", "out/", "my-", "campaigns/", "DIR/")


def _referenced_paths(text: str) -> set[str]:
    """Project-relative paths in backticks or markdown links (with a '/' or a known suffix)."""
    candidates = set(re.findall(r"`([^`\s]+)`", text)) | set(re.findall(r"\]\(([^)#\s]+)\)", text))
    paths = set()
    for candidate in candidates:
        candidate = candidate.rstrip(".,:;")
        if candidate.startswith(("http", "#", "<")) or any(c in candidate for c in "*<>{}=$"):
            continue
        if "/" not in candidate or candidate.startswith(OUTPUT_FOLDERS):
            continue
        if "." not in Path(candidate).name and not candidate.endswith("/"):
            continue  # a module path like drake_codesign.stl is not a file
        paths.add(candidate)
    return paths


@pytest.mark.parametrize("document", DOCUMENTS)
def test_documents_point_only_to_files_in_the_project(document):
    text = (ROOT / document).read_text()
    missing = []
    for path in sorted(_referenced_paths(text)):
        folders = (ROOT, ROOT / Path(document).parent, ROOT / "drake_codesign")
        if not any((folder / path).exists() for folder in folders):
            missing.append(path)
    assert not missing, f"{document} points to files that do not exist: {missing}"


def test_the_readme_python_example_runs_as_written(tmp_path, monkeypatch, capsys):
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Python API") :]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert len(code.strip().splitlines()) <= 7  # the five lines and their import
    script = tmp_path / "example.py"
    script.write_text(code)
    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(script), run_name="__main__")
    printed = capsys.readouterr().out
    assert printed.startswith("True ")
    assert sorted(p.name for p in (tmp_path / "out" / "api").glob("*.png"))


def test_readme_case_study_table_is_the_scripts_markdown_of_its_reports():
    """README "Case studies" shows, between its markers, exactly what
    ``analysis/case_studies.py --markdown`` makes of the reports in docs/case_studies/
    for today's rows (a row whose certificate changed, e.g. ``run``'s pick, has no report
    there until it is flown again: see the legend's command)."""
    script = runpy.run_path(str(ROOT / "analysis" / "case_studies.py"))
    reports = ROOT / "docs" / "case_studies"

    def report_of(mission, name, certificate, wind):
        path = reports / f"{script['folder_name'](mission.name, name, wind)}.json"
        assert path.is_file(), f"{path.name} missing: re-run the rows (README legend)"
        report = script["reusable"](path, mission.name, name, wind)
        assert report is not None, f"{path.name} is another row's report"
        return report

    table = script["build_table"](script["planned_rows"](script["ROWS"]), report_of)
    readme = (ROOT / "README.md").read_text()
    begin, end = "<!-- case_studies.py --markdown: begin -->\n", "<!-- case_studies.py: end -->"
    assert readme.split(begin)[1].split(end)[0] == table
    assert (reports / "table.md").read_text() == table
