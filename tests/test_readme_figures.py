"""The README's result tables are generated (handsim readme-figures) from the committed
docs/results/*.json and match them; a figure typed in by hand would fail here."""
from __future__ import annotations

import json

import pytest

from handsim import readme_figures as rf


def test_readme_matches_the_committed_figures():
    assert rf.check() == []


def test_a_hand_edited_figure_is_caught(tmp_path):
    text = rf.README.read_text()
    body = rf.readme_sections(text)["performance-table"]
    edited = text.replace(body, body.replace(" us |", " us (typed) |", 1))
    assert edited != text
    copy = tmp_path / "README.md"
    copy.write_text(edited)
    assert rf.check(copy) == ["performance-table"]


def test_sections_follow_the_figures():
    paper, bench, stream, opensim, sens_bench, study = rf.committed()
    changed = json.loads(json.dumps(bench))
    changed["step_us_h3ms"] = 1234.5
    assert "1234.5 us" in rf.sections(paper, changed, stream, opensim, sens_bench, study)["performance-table"]
    assert "1234.5 us" not in rf.sections(paper, bench, stream, opensim, sens_bench, study)["performance-table"]
    slower = json.loads(json.dumps(sens_bench))
    slower["scaling_1_to_2"] = 1.23
    assert "1.23x" in rf.sections(paper, bench, stream, opensim, slower, study)["sensitivity-bench-table"]


def test_missing_section_or_file_is_named(tmp_path):
    with pytest.raises(rf.FiguresError, match="no generated section 'paper-table'"):
        rf.readme_sections("# a README without markers\n")
    with pytest.raises(rf.FiguresError, match="nothing.json does not exist"):
        rf.update(tmp_path / "nothing.json", None, readme=tmp_path / "README.md")
