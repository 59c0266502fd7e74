"""The result tables of the README and the docs pages are generated (handsim readme-figures)
from the committed docs/results/*.json and match them; a figure typed in by hand would fail here."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from handsim import readme_figures as rf


def _copy_pages(tmp_path):
    """README.md and docs/*.md copied into tmp_path, as check() and update() read them."""
    (tmp_path / "docs").mkdir()
    for page in rf.pages():
        shutil.copy(rf.REPO_DIR / page, tmp_path / page)
    return tmp_path


def test_every_page_matches_the_committed_figures():
    assert rf.check() == []


def test_every_section_is_on_a_page_and_every_page_exists():
    on_pages = {name for names in rf.PAGES.values() for name in names}
    assert on_pages == set(rf.SECTIONS)
    for page in rf.PAGES:
        assert (rf.REPO_DIR / page).is_file(), page


def test_a_hand_edited_figure_is_caught_on_each_page(tmp_path):
    root = _copy_pages(tmp_path)
    for page, names in rf.PAGES.items():
        path = root / page
        text = path.read_text()
        name = names[0]
        body = rf.page_sections(text, names, page)[name]
        edited = text.replace(body, body.replace("|", "| (typed)", 1) if "|" in body else body + " (typed)", 1)
        assert edited != text
        path.write_text(edited)
        assert rf.check(root) == [f"{page}: {name}"]
        path.write_text(text)
    assert rf.check(root) == []


def test_update_rewrites_every_page(tmp_path):
    root = _copy_pages(tmp_path)
    readme = root / "README.md"
    text = readme.read_text()
    body = rf.readme_sections(text)["performance-table"]
    readme.write_text(text.replace(body, "stale"))
    perf = root / "docs" / "performance.md"
    ptext = perf.read_text()
    perf.write_text(ptext.replace(rf.page_sections(ptext, rf.PAGES["docs/performance.md"])["performance-notes"],
                                  "stale"))
    assert len(rf.check(root)) == 2
    rf.update(root=root)                        # the committed figures alone
    assert rf.check(root) == []
    assert readme.read_text() == text and perf.read_text() == ptext


def test_a_stray_or_missing_section_is_named(tmp_path):
    root = _copy_pages(tmp_path)
    page = root / "docs" / "testing.md"
    page.write_text(page.read_text() + "\n<!-- BEGIN study-table -->\n<!-- END study-table -->\n")
    with pytest.raises(rf.FiguresError, match=r"docs/testing.md has generated sections .*study-table"):
        rf.check(root)
    with pytest.raises(rf.FiguresError, match="no generated section 'paper-table'"):
        rf.readme_sections("# a README without markers\n")


def _with(figures, name, edit):
    changed = json.loads(json.dumps(figures))
    edit(changed[name])
    return changed


def test_sections_follow_the_figures():
    figures = rf.committed()
    assert set(figures) == set(rf.RESULT_FILES)
    faster = _with(figures, "bench", lambda b: b.__setitem__("step_us_h3ms", 1234.5))
    assert "1234.5 us" in rf.sections(faster)["performance-table"]
    assert "1234.5 us" not in rf.sections(figures)["performance-table"]
    slower = _with(figures, "sensitivity_bench", lambda b: b.__setitem__("scaling_1_to_2", 1.23))
    assert "1.23x" in rf.sections(slower)["sensitivity-bench-table"]
    # the paper's-joints column follows its own run's figures
    other = _with(figures, "paper_eq2", lambda p: p["mre"]["A"].__setitem__("min", 98.76))
    assert "98.76" in rf.sections(other)["paper-table"]
    assert "98.76" not in rf.sections(figures)["paper-table"]
    assert "hand24-paper" in rf.sections(figures)["paper-table"]
    # the embedded table follows its study's figures
    slow = _with(figures, "embedded", lambda e: e["models"]["hand24"]["targets"]["cortex-m7"]
                 ["instructions_per_step"].__setitem__("mean", 987654.0))
    assert "988 k" in rf.sections(slow)["embedded-table"]
    assert "988 k" not in rf.sections(figures)["embedded-table"]
    # the specific-tension table follows its study's figures
    other = _with(figures, "specific_tension", lambda t: t["muscles"][0].__setitem__("f_max_N", 4321.5))
    assert "4321.5" in rf.sections(other)["specific-tension-table"]
    assert "4321.5" not in rf.sections(figures)["specific-tension-table"]
    # the operator study's tables follow its study.json
    other = _with(figures, "operator", lambda o: o["calibration"][0].__setitem__("lambda_crit", 9.87))
    assert "| 9.87 |" in rf.sections(other)["operator-calibration-table"]
    assert "| 9.87 |" not in rf.sections(figures)["operator-calibration-table"]
    one = rf.sections(figures)["operator-one-motion-table"]
    assert one.count("/18)") == 5 * len(figures["operator"]["variants"])    # 9 one-motion targets x 2 seeds
    # the tendon-slack table's floor line follows its study's floor
    other = _with(figures, "tendon_slack", lambda t: t["floor"].__setitem__("tension_N", 1.4321))
    assert "floor: 1.432 N" in rf.sections(other)["tendon-slack-table"]
    assert "1.432 N" not in rf.sections(figures)["tendon-slack-table"]
    # the strength calibration's table follows its study's figures
    other = _with(figures, "strength_calibration", lambda c: c["current"]["wrist"].__setitem__("wrist_flexion_all", 54.321))
    assert "| the model file's F_max | 54.3 " in rf.sections(other)["strength-calibration-table"]
    assert "54.3" not in rf.sections(figures)["strength-calibration-table"]
    # the operator page's prose numbers: counted from the rows, the cost, the paper run's MREs
    doc = figures["operator"]
    notes = rf.sections(figures)["operator-study-notes"]
    assert f"- The study: {len(doc['rows'])} trials" in notes and "rests on 18 trials" in notes
    flipped = _with(figures, "operator", lambda o: o["rows"][0].__setitem__("success", not o["rows"][0]["success"]))
    pairs = rf.sections(flipped)["operator-study-notes"]
    agree = int(notes.split("agree on success in ")[1].split(" ")[0])
    assert f"agree on success in {agree - 1} of" in pairs or f"agree on success in {agree + 1} of" in pairs
    faster = _with(figures, "paper", lambda p: p["mre"]["A"].__setitem__("max", 77.77))
    assert "-77.77 1/s" in rf.sections(faster)["operator-check"]
    assert "A/max" not in rf.sections(faster)["operator-check"]          # now more unstable than lambda_crit
    lam = next(c["lambda_crit"] for c in doc["calibration"] if c["adapted"] and c["delay"] == doc["operator"]["delay"])
    assert f"at most {lam:.2f} rad/s" in rf.sections(figures)["operator-check"]
    none = _with(figures, "operator", lambda o: [r.__setitem__("success", False) for r in o["rows"]
                                                 if r["variant"] == "hand24"])
    line = next(x for x in rf.sections(none)["operator-findings"].splitlines() if x.startswith("- **hand24**"))
    assert "one-motion targets 0 % at 150-300 ms, 0% (0/18) at 100 ms" in line and "no success" in line


def test_every_result_file_has_an_option_and_every_section_a_builder():
    assert set(rf.BUILDERS) == set(rf.SECTIONS)
    assert len(set(rf.OPTION.values())) == len(rf.RESULTS)
    with pytest.raises(rf.FiguresError, match="no result file named nonsense"):
        rf.update({"nonsense": Path("x.json")})


def test_missing_file_is_named(tmp_path):
    with pytest.raises(rf.FiguresError, match="nothing.json does not exist"):
        rf.update({"paper": tmp_path / "nothing.json"}, root=tmp_path)


def test_check_command(capsys):
    assert rf.main(["--check"]) == 0
    assert "match docs/results/" in capsys.readouterr().out
