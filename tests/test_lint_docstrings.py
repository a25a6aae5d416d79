"""The docstring lint (tools/lint_docstrings.py, run by .ci/run outside the test count) and its parser."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[1] / "tools" / "lint_docstrings.py"
_spec = importlib.util.spec_from_file_location("lint_docstrings", _PATH)
lint = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(lint)


@pytest.mark.parametrize(
    ("doc", "expected"),
    [
        ("Parameters\n----------\nq, qd : array_like, shape (6,)\n    Joint angles in rad\n", {"q", "qd"}),
        ("Parameters\n----------\n**options\n    Passed on: see x.\nt:float\n    Time.\n", {"options", "t"}),
        ("Summary.\n\n    Parameters\n    ----------\n    g : (4, 4) array\n        Pose: a matrix.\n", {"g"}),
        ("Returns\n-------\nq : ndarray\n    Joint angles.\n", set()),
    ],
)
def test_section_parser(doc, expected):
    assert lint._documented(doc) == expected


def test_the_lint_catches_an_undocumented_argument(monkeypatch):
    def exp(s, scale):
        """Summary.

        Parameters
        ----------
        s : array_like
            A screw.

        Returns
        -------
        numpy.ndarray
        """
        return s

    fake = [("chasles.se3.exp", exp, exp.__doc__)]
    monkeypatch.setattr(lint, "_public_callables", lambda: iter(fake * 200))
    found = lint.problems()
    assert "chasles.se3.exp: undocumented argument(s) ['scale']" in found


def test_the_lint_lists_each_missing_annotation():
    def bare(self, q, dt: float = 0.1):
        return q

    def annotated(q: float, *args: int, **options: str) -> float:
        return q

    class Body:
        def __init__(self, mass: float):
            self.mass = mass

    assert lint.unannotated(bare) == ["q", "return"]
    assert lint.unannotated(annotated) == []
    assert lint.unannotated(Body.__init__) == []  # a constructor with an annotated argument: checked, None
    assert lint.unannotated(lambda: None) == ["return"]


def test_every_public_signature_is_annotated():
    assert lint.annotation_problems() == []
