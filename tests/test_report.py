"""The report builds end to end (on the tiny 'smoke' scale) with every section and figure."""
import re

from roughgas.verification.report import build_report

SECTIONS = ["Fig. 1", "Figs. 2-7", "Deviation from the theory", "Figs. 8-9", "The collision clock",
            "Pair correlation at contact", "Late-time ratio", "Cross-checks", "Hard cases",
            "What accuracy costs in time", "Discussion", "Wall times"]


def test_report_builds_with_every_section(tmp_path):
    md = build_report("smoke", tmp_path / "rep", log=lambda m: None)
    text = md.read_text()
    for s in SECTIONS:
        assert f"## {s}" in text, s
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(images) >= 13
    for img in images:
        assert (tmp_path / "rep" / img).stat().st_size > 1000, img
    html = (tmp_path / "rep" / "report.html").read_text()
    assert html.count("<img") == len(images) and "<table>" in html
    # the cross-check rows report no mismatch
    assert "| fast vs reference, event for event |" in text and "| none |" in text
