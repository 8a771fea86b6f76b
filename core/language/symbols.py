"""The translator's ids and output symbols, without torch: what its training, its decoder and its calibration
share (the T5 itself is :mod:`robotask.core.language.model`'s)."""

from __future__ import annotations

import re

PAD, EOS, UNK = 0, 1, 2
BYTE_OFFSET = 3  # ByT5's ids: byte b is id b + 3
N_BYTE_IDS = 256 + BYTE_OFFSET
OPERATOR_SYMBOLS = ("AND", "OR", "NOT", "(", ")")
ANY_SYMBOL = "ANY"
MAX_INPUT_BYTES = 160
MAX_OUTPUT = 16


def target_symbols(target: str) -> list[str]:
    """The output symbols of an expression's text: tokens, operators and brackets."""
    return re.findall(r"\(|\)|[^\s()]+", target)
