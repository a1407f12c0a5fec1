"""The report's seed-spread and click-landing sections, found by their files."""

from __future__ import annotations

from cadon_viz.eval.report import build_report


def test_report_quotes_seed_tables_and_landing_with_their_commands(tmp_path):
    results = tmp_path / "results"
    (results / "seeds").mkdir(parents=True)
    (results / "seeds" / "seeds.md").write_text("| method | <0.05 |\n|---|---|\n| don | 0.4 |\n")
    (results / "seeds" / "command.txt").write_text("python scripts/seed_table.py a b\n")
    (results / "landing").mkdir()
    (results / "landing" / "landing.md").write_text("| model | matches |\n|---|---|\n| don | 9 |\n")
    (results / "landing" / "landing.png").write_bytes(b"\x89PNG")
    (results / "landing" / "command.txt").write_text("cadon-viz eval landing ds\n")
    text = build_report(results, tmp_path / "out" / "report.md").read_text()
    assert "## Over training seeds: seeds" in text and "python scripts/seed_table.py a b" in text
    assert "| don | 0.4 |" in text
    assert "## Where clicks land: landing" in text and "cadon-viz eval landing ds" in text
    assert "![landing_landing.png](landing_landing.png)" in text
    assert (tmp_path / "out" / "landing_landing.png").read_bytes() == b"\x89PNG"
