"""How wide pdflatex sets a line of table text in a one-column 10pt article's ``\\small``
(Computer Modern at 9 pt, LaTeX's default OT1 fonts), so that the report can lay a table out to
fit the text block unscaled without running LaTeX."""

from __future__ import annotations

from functools import lru_cache

TEXT_WIDTH = 345.0  # pt: \textwidth (= \linewidth outside lists) of a one-column 10pt article
TABCOLSEP = 6.0  # pt: LaTeX's space on either side of every tabular column

# pt (regular, bold): each printable ASCII character as the report escapes it, measured with
# \setbox0\hbox{\small X} (and \small\bfseries X) and rounded up to 0.1 pt. Kerns and ligatures
# are left out: in Computer Modern nearly all of them narrow a word, and the rounding outweighs the
# few that widen one (on the committed tables the estimate is 0.8-1.4% wider than LaTeX's).
_WIDTHS = {
    "',.:;[]`il|": (2.6, 3.0), "!": (2.6, 3.3), "fj": (2.9, 3.3), " -": (3.1, 3.6), "_": (3.4, 3.9),
    "I": (3.4, 4.1), "()t": (3.6, 4.2), "s": (3.7, 4.3), "r": (3.7, 4.4), "cz": (4.2, 4.8), "e": (4.2, 4.9),
    "?": (4.4, 5.1), "a": (4.7, 5.2), "$*/0123456789\\^go{}": (4.7, 5.4), "J": (4.8, 5.5),
    "kqvxy": (4.9, 5.7), "Sbdhnpu": (5.2, 6.0), "Z": (5.7, 6.6), "L": (5.8, 6.4), "F": (6.1, 6.7),
    "E": (6.3, 7.0), "P": (6.3, 7.3), "B": (6.6, 7.6), "T": (6.7, 7.5), "Cw": (6.7, 7.7), "R": (6.9, 8.0),
    "AVXY": (7.0, 8.1), "U": (7.0, 8.2), "HN": (7.0, 8.4), "D": (7.1, 8.2), "OQ": (7.2, 8.0),
    "&+<=>@": (7.2, 8.3), "~": (7.2, 7.2), "K": (7.2, 8.4), "G": (7.3, 8.4), "#%m": (7.8, 8.9), "M": (8.5, 10.1),
    "W": (9.6, 11.0),
    # The marks the report writes in LaTeX's own spelling (render._LATEX_CHARS).
    "±": (7.2, 7.2), "σ": (5.7, 5.7), "†‡": (4.0, 4.0), "—": (9.3, 10.7), "–": (4.7, 5.4),
}
_WIDTH = {char: pair for chars, pair in _WIDTHS.items() for char in chars}
# Any other character (accented letters, ...): as wide as an em dash, wider than nearly any glyph.
_OTHER = _WIDTH["—"]


@lru_cache(maxsize=4096)  # a layout search asks for the same cells many times
def width(text: str, bold: bool = False) -> float:
    """The natural width (pt) of ``text`` on one line, an estimate that errs wide."""
    return sum(_WIDTH.get(char, _OTHER)[bold] for char in text)
