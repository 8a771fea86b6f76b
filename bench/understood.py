"""How the translator's outcome on the frozen outside set measures against its targets, per blind batch:

    python bench/understood.py [--models DIR]

understood at once: acted on with the right meaning without a read-back, of the answerable lines; read-backs: of all
lines; right after at most one read-back: at once or confirmed, of the answerable lines; confidently wrong: acted on
another meaning (or on a request that must not be acted on), of all lines; refused: answerable lines rejected.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from robotask.cli.models import load_translator
from robotask.core.language.outside import judge, load


def figures(results) -> dict[str, float]:
    answerable = [v for line, _, v in results if not line.meaning.startswith("!")]
    every = [v for _, _, v in results]
    n, a = max(1, len(every)), max(1, len(answerable))
    return {
        "lines": len(every),
        "answerable": len(answerable),
        "at once": answerable.count("right") / a,
        "read-backs": sum(v in ("confirmed", "asked back wrong") for v in every) / n,
        "right after at most one read-back": sum(v in ("right", "confirmed") for v in answerable) / a,
        "confidently wrong": sum(v in ("confidently wrong", "silently dropped") for v in every) / n,
        "refused": answerable.count("refused") / a,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument(
        "--models", type=Path, help="a folder holding translator-<world> to measure instead of the shipped ones"
    )
    args = ap.parse_args()
    lines = load()
    translators = {w: load_translator(w, args.models) for w in ("two", "three")}
    results, _ = judge(translators, lines)
    groups = {
        "batch 1 (written before the reader; built with it in view)": {1},
        "lines added with the places and verbs (written after that code)": {None},
        "blind batches 2-4 (each measured once, then rules generalised from them)": {2, 3, 4},
        "batch 5 (measured before this translator; reader rules generalised from it)": {5},
        "batch 6 (measured once with the first translator of the grammar; the families grew after)": {6},
        "batch 7 (blind: written before the shipped translator was measured; measured once)": {7},
        "batch 8 (blind: written after the structural rework, before any measurement with it; measured once)": {8},
        "batch 9 (blind: written before the reader read back unknown ordinary words; measured before and after)": {9},
        "batch 10 (blind: written after batch 9's change, before any measurement of it; measured once)": {10},
        "batch 11 (blind: written after the reader's last change, before any measurement with it; measured once)": {11},
        "batch 12 (blind: written after every change of this work but the last two, before any measurement with it; "
        "measured once)": {12},
        "batch 13 (blind: written after every change of the work before batch 14, before any measurement with it; "
        "measured once)": {13},
        "batch 14 (blind: written before the changes that followed it; measured once before them and once after)": {14},
        "batch 15 (blind: written after batch 14's changes, before any measurement with them; measured once)": {15},
        "batch 16 (blind: written after batch 15's misses were mended; measured once)": {16},
        "batch 17 (blind, 205 lines: written after batch 16's misses were mended; measured once)": {17},
        "batch 18 (blind, 205 lines: written after batch 17's misses were mended, the last change; measured once)": {
            18
        },
        "all": None,
    }
    keys = ("at once", "read-backs", "right after at most one read-back", "confidently wrong", "refused")
    print("| lines | n (answerable) | " + " | ".join(keys) + " |")
    print("|---|---|" + "---|" * len(keys))
    for name, batches in groups.items():
        chosen = [r for r in results if batches is None or r[0].batch in batches]
        f = figures(chosen)
        print(f"| {name} | {f['lines']} ({f['answerable']}) | " + " | ".join(f"{f[k]:.1%}" for k in keys) + " |")


if __name__ == "__main__":
    main()
