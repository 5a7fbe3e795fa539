"""The documentation the code points to exists in the repository."""

import re
from pathlib import Path

import socp

CHECKOUT = Path(__file__).resolve().parents[2]


def test_docstrings_point_to_docs_in_the_repository():
    method = (CHECKOUT / "docs" / "method.md").read_text()
    sections = set(re.findall(r"^## (\d+)\. ", method, flags=re.M))
    package = Path(socp.__file__).parent
    for path in package.rglob("*.py"):
        text = path.read_text()
        assert "DESIGN.md" not in text and "../shared" not in text, path
        for numbers in re.findall(r"docs/method\.md,? \(?sections? ([\d-]+)", text):
            for n in numbers.split("-"):
                assert n in sections, (path, n)
