"""The docs pages' generated sentences follow their results: each generator, fed the committed
result with one figure changed, says something else (tests/test_readme_figures.py checks that
the pages equal what the committed results give)."""
from __future__ import annotations

import copy
import json
from pathlib import Path

from handsim.operator import report as operator_report
from handsim.studies import passive_joints, srs, srs_stiffness, tendon_slack

RESULTS = Path(__file__).resolve().parent.parent / "docs" / "results"


def _load(name: str):
    return json.loads((RESULTS / name).read_text())


def test_srs_findings_follow_the_held_equilibria_and_the_pulses():
    res = _load("srs/srs.json")
    text = srs.findings(res, 9)
    assert "at A and L of hand24, and only there" in text and "(the plain model's default is 9 ms)" in text
    changed = copy.deepcopy(res)
    changed["models"]["hand24"]["linear"]["A/min"]["on"]["mre"] = 5.0       # A/min no longer held
    assert "at A/max and L of hand24" in srs.findings(changed)
    changed["models"]["hand24"]["largest_step"]["4 ms"]["on"] = False
    assert "set `solver.h` to 3 ms or less" in srs.findings(changed)


def test_stiffness_findings_follow_the_grip_and_the_human_values():
    res = _load("srs/stiffness.json")
    assert "stiffens the wrist the wrong way" in srs_stiffness.findings(res)
    changed = copy.deepcopy(res)
    grip = changed["models"]["hand24"]["grip"]
    grip[-1]["off"] = grip[0]["off"] + 0.25
    text = srs_stiffness.findings(changed)
    assert "wrong way" not in text and "without the element it adds 0.25" in text


def test_tendon_slack_findings_follow_the_rows():
    res = _load("tendon_slack.json")
    assert "every finger DoF with its curve" in tendon_slack.findings(res)
    changed = copy.deepcopy(res)
    row = next(r for r in changed["rows"] if r["label"].startswith("model file"))
    row["kamper_missed"] = ["pm3_flexion"]
    row["tenodesis_deg"]["5"] = 12.0
    text = tendon_slack.findings(changed)
    assert "missed: pm3_flexion" in text and "The little finger sets the floor (12 deg" in text


def test_passive_joints_summary_counts_every_unstable_eigenvalue():
    rows = _load("passive_joints.json")
    n = sum(r["curves_resolved"]["n_unstable"] for r in rows)
    assert f"{n} unstable eigenvalues over the 8." in passive_joints.summary(rows)
    changed = copy.deepcopy(rows)
    changed[0]["curves_resolved"]["n_unstable"] += 5
    assert f"{n + 5} unstable eigenvalues over the 8." in passive_joints.summary(changed)


def test_operator_sentences_follow_the_trials():
    doc = _load("operator/study.json")
    assert operator_report.postures_note(doc).startswith("No variant's")
    changed = copy.deepcopy(doc)
    row = next(r for r in changed["rows"] if r["target"] == "posture A")
    row["success"] = True
    assert "posture A 1 of" in operator_report.postures_note(changed)
    before = operator_report.success_summary(doc)
    for r in changed["rows"]:
        r["completion_time"] = (r["completion_time"] or 0.0) + 1.0
    assert operator_report.success_summary(changed) != before


def test_sensitivity_findings_follow_the_ranks():
    from handsim.studies.sensitivity import findings

    summary = _load("sensitivity/summary.json")
    text = findings.findings(summary)
    rank = findings.morris_rank(summary, "mre_max", "damping:thumb")
    assert f"the thumb's damping ranks {findings._ordinal(rank)} of 88" in text
    changed = copy.deepcopy(summary)
    m = changed["morris"]["mre_max"]
    m["mu_star"][m["names"].index("damping:thumb")] = max(m["mu_star"]) + 1.0
    assert "the thumb's damping ranks first of 88" in findings.findings(changed)
    spread = findings.spread_finding(summary)
    k = max(range(8), key=lambda i: summary["baseline"]["mre"][i])
    lb = summary["baseline"]["labels"][k]
    d = summary["morris_mre_spread"][lb]
    assert f"{lb} ({summary['baseline']['mre'][k]:.1f} 1/s), stays near in {d['near']} of {d['found']} samples" in spread
    moved = copy.deepcopy(summary)
    for e in moved["morris_mre_spread"].values():
        e["near"] = e["found"]
    text = findings.spread_finding(moved)
    assert "(100.0%) stay within 10 deg at every joint" in text and "other postures" not in text
    assert "other postures" in spread
    paper = _load("sensitivity_paper/summary.json")
    assert paper["model"] == "hand24-paper"
    text = findings.paper_comparison(paper)
    rank = findings.morris_rank(paper, "mre_max", "damping:thumb")
    kept, n_eq = findings.kept_equilibria(paper)
    assert f"the thumb's damping ranks {findings._ordinal(rank)} of {paper['groups']}" in text
    assert text.endswith(f"a sample finds an equilibrium from {kept:.1f} of the {n_eq} baseline ones.")
    changed = copy.deepcopy(paper)
    changed["morris_failures"]["mean_lost_equilibria"] = n_eq - 0.5
    assert findings.paper_comparison(changed).endswith(f"from 0.5 of the {n_eq} baseline ones.")
    assert [findings._ordinal(n) for n in (2, 11, 12, 21, 69, 103)] == ["second", "11th", "12th", "21st", "69th", "103rd"]


def test_cocontraction_note_follows_the_sweep():
    sweep = _load("operator/cocontraction.json")
    assert "no level completes more targets than c0 = 0." in operator_report.cocontraction_note(sweep)
    changed = copy.deepcopy(sweep)
    top = changed["levels"][-1]
    top["successes"] = 12
    top["completed"] = list(changed["targets"][:12])
    text = operator_report.cocontraction_note(changed)
    assert f"c0 = {top['cocontraction']:g} completes the most." in text
    assert operator_report.cocontraction_note(None).startswith("(no co-contraction sweep")


def test_float32_tables_follow_the_study():
    from handsim.embedded import float32_tables

    res = _load("embedded_float32.json")
    table = float32_tables.paper_table(res)
    assert table.count("\n") == 1 + sum(len(e["paper_test"]) for e in res["models"].values())
    changed = copy.deepcopy(res)
    p = changed["models"]["hand24"]["paper_test"][0]
    p.pop("float32_vs_float64")
    p["float64_error"], p["float32_error"] = -6, None
    assert "double refused (HS_ERR_DIVERGED), float ran" in float32_tables.paper_table(changed)
    rows = float32_tables.processors_table(res).splitlines()[2:]
    assert [r.split(" | ")[0].lstrip("| ") for r in rows] == [label for _, label in float32_tables.TARGETS]
    assert "bit for bit the float build here" in rows[1]


def test_strength_calibration_findings_follow_the_grid():
    from handsim.studies import strength_calibration

    res = _load("strength_calibration.json")
    text = strength_calibration.findings(res, (88.0, 248.0))
    first = next(r for r in res["rows"] if r["feasible"])
    assert f"Below {first['sigma']:g} N/cm2 the tendon-slack calibration is impossible" in text
    assert "imply 88-248 N/cm2" in text
    changed = copy.deepcopy(res)
    changed["current"]["wrist"]["ulnar_deviation_all"] = changed["current"]["delp"]["ulnar_deviation_all"]["mean"] + 1.0
    assert "the ulnar +1.0." in strength_calibration.findings(changed)
    src = res["source"]
    assert src["feasible"]
    w = [src["wrist"][t] for t in strength_calibration.WRIST_TESTS]
    assert ("would be " + ", ".join(f"{v:.1f}" for v in w) + " N m") in text
    changed["source"]["wrist"]["wrist_flexion_all"] = 3 * changed["source"]["delp"]["wrist_flexion_all"]["mean"]
    assert "up to 3.0 times too strong" in strength_calibration.findings(changed)
    changed["source"] = {"feasible": False, "refused": "EDCI: no tendon slack", "within": {}}
    assert "With the source F_max the tendon-slack calibration refuses (EDCI: no tendon slack)" in \
        strength_calibration.findings(changed)
