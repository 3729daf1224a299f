"""The documentation quotes its figures from the benchmarks' JSON: a figure written as a link
``[222 s](benchmarks/results.json#demo_2026_12_17/wall_seconds)`` (path of keys after '#', '/'-separated, URL-quoted; an
optional ``*100`` scales a fraction to a percentage) must show the JSON's value at the precision it is printed
with. Also: every page is reachable from the README's contents, relative links resolve, and withdrawn claims stay
in docs/withdrawn.md."""

from __future__ import annotations

import json
import re
from pathlib import Path
from urllib.parse import unquote

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
QUOTE = re.compile(r"\[([^\]]*?)\]\(((?:\.\./)?benchmarks/[\w.]+\.json)#([^)\s*]+)(?:\*(\d+))?\)")
NUMBER = re.compile(r"-?\d[\d,]*(?:\.\d+)?")
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)\s]*)?\)")


def _value(doc: dict, path: str):
    for key in map(unquote, path.split("/")):  # a '/' inside a key is written %2F
        doc = doc[int(key)] if isinstance(doc, list) else doc[key]
    return doc


def quotes(text: str) -> list[tuple[str, str, str, int]]:
    return [(m.group(1), m.group(2), m.group(3), int(m.group(4) or 1)) for m in QUOTE.finditer(text)]


def check_quote(page: Path, shown: str, source: str, path: str, scale: int) -> None:
    doc = json.loads((page.parent / source).read_text())
    try:
        value = _value(doc, path)
    except (KeyError, IndexError, ValueError) as e:
        raise AssertionError(f"{page.name}: {source}#{path} is not in the JSON ({e})") from None
    m = NUMBER.search(shown)
    assert m, f"{page.name}: the quote [{shown}] shows no number"
    text = m.group(0).replace(",", "")
    decimals = len(text.split(".")[1]) if "." in text else 0
    assert round(float(value) * scale, decimals) == pytest.approx(float(text), abs=0.51 * 10 ** -decimals), \
        f"{page.name}: [{shown}] quotes {source}#{path} = {value}"


def test_the_checker_catches_a_wrong_figure(tmp_path):
    (tmp_path / "benchmarks").mkdir()
    (tmp_path / "benchmarks" / "b.json").write_text(json.dumps({"a": {"b": 0.3527}, "n": [1, 222.4]}))
    page = tmp_path / "p.md"
    good = "[0.35×](benchmarks/b.json#a/b), [35.3 %](benchmarks/b.json#a/b*100) and [222 s](benchmarks/b.json#n/1)"
    for q in quotes(good):
        check_quote(page, *q)
    assert len(quotes(good)) == 3
    for bad in ("[0.36×](benchmarks/b.json#a/b)", "[35 %](benchmarks/b.json#a/b)", "[1](benchmarks/b.json#a/c)"):
        with pytest.raises(AssertionError):
            check_quote(page, *quotes(bad)[0])


def test_every_quoted_figure_is_the_json_s():
    n = 0
    for page in PAGES:
        for q in quotes(page.read_text()):
            check_quote(page, *q)
            n += 1
    assert n >= 10, f"only {n} figures are quoted from the benchmarks' JSON"


def test_the_readme_is_short_and_its_contents_reach_every_page():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    contents = (ROOT / "docs" / "README.md").read_text()
    for page in PAGES[1:]:
        if page.name != "README.md":
            assert f"({page.name})" in contents, f"docs/README.md does not list {page.name}"
    assert "docs/README.md" in readme


def test_relative_links_resolve():
    for page in PAGES:
        for target in LINK.findall(page.read_text()):
            if "://" in target or target.startswith("mailto:"):
                continue
            assert (page.parent / target).exists(), f"{page.relative_to(ROOT)} links to {target}, which is not there"


def test_withdrawn_claims_stay_in_their_section():
    for page in PAGES:
        if page.name == "withdrawn.md":
            continue
        for line in page.read_text().splitlines():
            if re.search(r"\bwithdrawn\b", line, re.I):
                assert "withdrawn.md" in line or "withdrawn](" in line, \
                    f"{page.relative_to(ROOT)} mentions a withdrawn result without pointing to docs/withdrawn.md: {line}"
