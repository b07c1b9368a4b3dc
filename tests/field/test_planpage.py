"""plan.html in a real headless Chromium (Debian's chromium; .ci/run installs it)."""

import json
import re
import shutil

import pytest

from hmapsearch.errors import HmapsearchError
from hmapsearch.field import browser
from hmapsearch.field.planpage import check_page

needs_chromium = pytest.mark.skipif(browser.chromium() is None,
                                    reason="no chromium (apt-get install chromium)")


def _segment_rows(out):
    return sum(1 for _ in (out / "segments.csv").open(encoding="utf-8")) - 1


def test_the_page_is_self_contained(synth_plan):
    plan, out = synth_plan
    text = (out / "plan.html").read_text(encoding="utf-8")
    # no fetch of anything: no external script, style, image or link
    assert not re.search(r'(src|href)="(https?:)?//', text)
    assert "<script src" not in text and "<link" not in text
    data = json.loads(re.search(r'id="route-data">(.*?)</script>', text, re.S).group(1))
    assert [r["uav"] for r in data] == [1, 2]
    assert len(data[0]["t"]) == plan.paths.shape[0]


@needs_chromium
def test_the_page_runs_in_chromium_without_errors(synth_plan, tmp_path):
    plan, out = synth_plan
    loaded = check_page(out / "plan.html", routes=plan.paths.shape[1],
                        segment_rows=_segment_rows(out))
    assert "Segments (sortie 1)" in loaded.dom
    shot = browser.screenshot(out / "plan.html", tmp_path / "plan-html.png")
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000


@needs_chromium
def test_a_script_error_is_caught(synth_plan, tmp_path):
    # the check is not blind: a page whose script throws, or logs an error, fails it
    _, out = synth_plan
    text = (out / "plan.html").read_text(encoding="utf-8")
    broken = tmp_path / "broken.html"
    broken.write_text(text.replace("apply();\n  document.body", "apply(); nope();\n  "
                                   "document.body"), encoding="utf-8")
    with pytest.raises(HmapsearchError, match="nope is not defined"):
        check_page(broken, routes=2)
    shutil.copy(out / "plan.html", tmp_path / "ok.html")
    with pytest.raises(HmapsearchError, match="3 routes expected"):
        check_page(tmp_path / "ok.html", routes=3)
