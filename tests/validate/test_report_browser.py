"""The page checks of the browser test fail where they should (headless Chromium).

The report itself is checked in test_pipeline_report.py (it shares the stack-a run);
these pages prove each check can fail: a page wider than the window, a table wider than
the body, a broken image, a lost value, and that a wide report table is split to fit.
"""

from __future__ import annotations

import pytest
from browser import check_page

from piezoid.validate.report_html import render_html

pytestmark = pytest.mark.slow

PNG_1PX = bytes.fromhex(
    "89504e470d0a1a0a0000000d4948445200000001000000010806000000"
    "1f15c4890000000d49444154789c6360000002000001e221bc330000000049454e44ae426082"
)


def _doc(tables, images=()):
    sec = {"tables": [], "images": []}
    return {
        "summary": {"items": {"x": 1.0}, "pass": True, "criteria": ["no acceptance criteria"]},
        "sections": {
            "hysteresis": {"tables": tables, "images": list(images)},
            "plant": sec,
            "controllers": sec,
            "closed_loop": sec,
        },
    }


def test_checks_catch_overflow_broken_images_and_lost_values(tmp_path):
    page = tmp_path / "bad.html"
    page.write_text(
        "<!DOCTYPE html><html><body style='max-width:40em'>"
        "<div><table><tr><td style='white-space:nowrap'>" + "wide " * 400 + "</td></tr>"
        "</table></div><img alt='gone' src='data:image/png;base64,AAAA'>"
        "<p>rmse nan um, gain None</p></body></html>"
    )
    problems = check_page(page).problems()
    assert any("body overflows" in p for p in problems), problems
    assert any("table wider than the body" in p for p in problems), problems
    assert any("broken image: gone" in p for p in problems), problems
    assert any("'nan'" in p for p in problems) and any("'None'" in p for p in problems)


def test_a_wide_table_is_split_to_fit_1280_px_and_print(tmp_path):
    headers = ["configuration"] + [f"metric number {i} with a long name [µm]" for i in range(16)]
    rows = [[f"configuration {k}", *[1234.5678 * (i + 1) for i in range(16)]] for k in range(5)]
    doc = _doc([{"title": "wide", "headers": headers, "rows": rows}], ["one.png"])
    page = tmp_path / "report.html"
    page.write_text(render_html(doc, {"one.png": PNG_1PX}))
    text = page.read_text()
    assert "wide (part 3 of 3)" in text  # 16 metrics, 6 per part beside the key column
    for width, media in ((1280, False), (700, True)):  # a laptop window; A4 paper, printed
        check = check_page(page, width=width, print_media=media)
        assert check.problems() == [], (width, check.problems())
        assert check.viewport == width
