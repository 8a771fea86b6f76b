"""Figures of the shipped translators: held-out exact match, rejection of unknown words, latency, cold start.

python bench/translator.py [--world two|three] [--show-errors] [--models DIR]
python bench/translator.py --outside [--batch N] [--show-errors]   (the frozen outside set, both worlds)
"""

from __future__ import annotations

import argparse
import random
import re
import subprocess
import sys
import time
from pathlib import Path

from robotask.core.artifacts import shipped_artifact
from robotask.core.language.corpus import NO_PREFERENCE, build_corpus
from robotask.core.language.grammar_corpus import grammar_examples
from robotask.core.language.model import Translator
from robotask.core.language.vocabulary import FOREIGN_ATTRIBUTE_WORDS


def load_translator(world: str, models=None) -> Translator:
    return Translator.load(shipped_artifact("translator", world, models), world)


INVENTED = ["xyzzy", "blorf", "quux", "zarp", "flimble", "snorkel", "wibble", "grommet", "plinth", "fnord"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--world", default="two")
    ap.add_argument("--show-errors", action="store_true", help="print every held-out example translated wrongly")
    ap.add_argument(
        "--models", type=Path, help="a folder holding translator-<world> to measure instead of the shipped one"
    )
    ap.add_argument("--outside", action="store_true", help="judge the frozen outside set of both worlds, by category")
    ap.add_argument(
        "--agreement",
        action="store_true",
        help="with --outside: per agreement threshold, how the "
        "differing readings of the chosen lines would fare (read back, acted on rightly, wrongly)",
    )
    ap.add_argument(
        "--batch", type=int, action="append", help="with --outside: only the lines of this blind batch (repeatable)"
    )
    args = ap.parse_args()
    if args.outside and args.agreement:
        return agreement(args)
    if args.outside:
        return outside(args)
    tr = load_translator(args.world, args.models)
    seed = tr.manifest["corpus_seed"]
    # a fresh held-out sample (another seed than training's), from the held-out templates only
    _, held = build_corpus(tr.voc, seed + 1, n_train=0, n_held_out=4000)
    grammar(tr, args.world, grammar_examples(tr.voc, seed + 7, 1400, held_out=True))
    results = tr.translate_many([e.text for e in held])
    right = [
        (r.no_preference and e.target == NO_PREFERENCE) or (r.expression is not None and str(r.expression) == e.target)
        for r, e in zip(results, held)
    ]
    from robotask.core.expr import parse
    from robotask.core.language.outside import truth

    def meaning(r, e) -> bool:  # the same objects of the world, whatever the string
        if not r.ok:
            return False
        want = truth(args.world, anything=True) if e.target == NO_PREFERENCE else truth(args.world, parse(e.target))
        return truth(args.world, r.expression, r.no_preference) == want

    by_meaning = [meaning(r, e) for r, e in zip(results, held)]
    rejected = sum(not r.ok for r in results)
    confirmed = sum(r.confirm for r in results)
    print(
        f"held-out templates: exact match {sum(right) / len(held):.2%} ({len(held)} examples), the same meaning "
        f"{sum(by_meaning) / len(held):.2%}, false rejections {rejected / len(held):.2%}, read back for confirmation "
        f"{confirmed / len(held):.2%}"
    )
    if args.show_errors:
        for e, r, ok in zip(held, results, right):
            if not ok:
                print(
                    f"  [{e.family}] {e.text!r} -> {r.expression if r.ok else 'rejected: ' + str(r.error)} (want "
                    f"{e.target})"
                )
    families = {}
    for e, ok, same in zip(held, right, by_meaning):
        families.setdefault(e.family, []).append((ok, same))
    for f, v in sorted(families.items()):
        print(
            f"  {f:21s} exact {sum(a for a, _ in v) / len(v):.2%}, meaning {sum(b for _, b in v) / len(v):.2%} "
            f"({len(v)})"
        )

    rng = random.Random(0)
    known = set(tr.words.known)
    foreign = sorted(FOREIGN_ATTRIBUTE_WORDS - known)
    texts, words = [], []
    for i in range(400):
        w = foreign[i % len(foreign)] if i % 2 == 0 else INVENTED[i % len(INVENTED)]
        t = rng.choice(["pick up the {w} ball", "the {w} key", "grab the {w} one", "{w}", "a {w} box please"])
        texts.append(t.format(w=w))
        words.append(w)
    out = tr.translate_many(texts)
    named = sum((not r.ok) and w in r.unknown_words for r, w in zip(out, words))
    left_out = sum(r.ok and r.confirm and w in r.unknown_words for r, w in zip(out, words))
    acted = sum(r.ok and not r.confirm for r in out)
    print(
        f"unknown attribute words rejected and named: {named / len(texts):.2%} of {len(texts)} "
        f"({len(foreign)} foreign attribute words, {len(INVENTED)} invented words); left out, named and read back "
        f"{left_out / len(texts):.2%}; acted on at once {acted / len(texts):.2%}"
    )

    sample = [e.text for e in held[:200]]
    for t in sample[:10]:
        tr.translate(t)
    t0 = time.perf_counter()
    for t in sample:
        tr.translate(t)
    print(f"warm translation: {(time.perf_counter() - t0) / len(sample) * 1000:.1f} ms per instruction")

    def timed(cmd: list[str], n: int = 3) -> float:
        best = float("inf")
        for _ in range(n):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=False, capture_output=True)
            best = min(best, time.perf_counter() - t0)
        return best

    def paired(a: list[str], b: list[str], n: int = 10) -> tuple[float, float]:
        """Best of ``n`` of each, run in turns, so that a change in the machine's load meets both alike."""
        times: tuple[list[float], list[float]] = ([], [])
        for _ in range(n):
            for cmd, out in ((a, times[0]), (b, times[1])):
                t0 = time.perf_counter()
                subprocess.run(cmd, check=False, capture_output=True)
                out.append(time.perf_counter() - t0)
        return min(times[0]), min(times[1])

    models = ["--models", str(args.models)] if args.models else []
    # robotask's modules compiled to bytecode first, as an install leaves them (with PYTHONDONTWRITEBYTECODE set, a
    # changed module would otherwise be compiled from source on every start)
    import compileall

    compileall.compile_dir(
        str(Path(__file__).resolve().parent.parent),
        quiet=2,
        rx=re.compile(r"[/\\](?:\.venv|build|tests|bench|\.git)[/\\]"),
    )
    cold, floor = paired(
        ["robotask", "translate", "pick up the red ball", "--world", args.world, *models],
        [sys.executable, "-c", "import numpy, typer, rich"],
    )
    print(
        f"cold `robotask translate`: {cold:.2f} s ({cold / floor:.2f}x `import numpy, typer, rich`: {floor:.2f} s; "
        "in turns, best of 10)"
    )


def grammar(tr, world: str, held: list) -> None:
    """The grammar's families on a fresh sample of their held-out templates: the T5 alone and both readings."""
    from robotask.core.expr import parse
    from robotask.core.language.outside import truth
    from robotask.core.language.training import exact_match

    _, _, decoded = exact_match(tr, held)
    results = tr.translate_many([e.text for e in held])
    meaning = [
        r.ok and r.expression is not None and truth(world, r.expression) == truth(world, parse(e.target))
        for r, e in zip(results, held)
    ]
    at_once = [m and not r.confirm for m, r in zip(meaning, results)]
    print(
        f"grammar families, held-out templates ({len(held)}): T5 exact match {sum(decoded) / len(held):.2%}; with the "
        f"reader: the same meaning {sum(meaning) / len(held):.2%}, at once {sum(at_once) / len(held):.2%}, read back "
        f"{sum(r.confirm for r in results) / len(held):.2%}, acted on wrongly "
        f"{sum(r.ok and not r.confirm and not m for r, m in zip(results, meaning)) / len(held):.2%}"
    )
    families: dict = {}
    for e, ok, once in zip(held, decoded, at_once):
        families.setdefault(e.family, []).append((ok, once))
    for f, v in sorted(families.items()):
        print(
            f"  {f:21s} T5 exact {sum(a for a, _ in v) / len(v):.2%}, at once {sum(b for _, b in v) / len(v):.2%} "
            f"({len(v)})"
        )


def _chosen(args) -> tuple[list, dict]:
    """The outside lines of the chosen batches (all without --batch) and a translator for each of their worlds."""
    from robotask.core.language.outside import load

    lines = [line for line in load() if not args.batch or line.batch in args.batch]
    return lines, {w: load_translator(w, args.models) for w in sorted({line.world for line in lines})}


def outside(args) -> None:
    """The frozen outside set: per category, how many lines were right, confirmed, refused, wrong or dropped."""
    from collections import Counter

    from robotask.core.language.outside import VERDICTS, judge

    lines, translators = _chosen(args)
    results, counts = judge(translators, lines)
    width = max(len(c) for c in counts)
    print(f"{'category':{width}s} {'lines':>5s} " + " ".join(f"{v:>17s}" for v in VERDICTS))
    total = Counter()
    for cat, c in counts.items():
        total.update(c)
        print(f"{cat:{width}s} {sum(c.values()):5d} " + " ".join(f"{c[v]:17d}" for v in VERDICTS))
    n = sum(total.values())
    print(f"{'all':{width}s} {n:5d} " + " ".join(f"{total[v]:17d}" for v in VERDICTS))
    answerable = sum(1 for line in lines if not line.meaning.startswith("!"))
    right = total["right"] + total["confirmed"]
    print(
        f"right {right / n:.1%} of all lines (at once {total['right'] / n:.1%}, after a confirmation "
        f"{total['confirmed'] / n:.1%}); confidently wrong {total['confidently wrong'] / n:.1%}; silently dropped "
        f"{total['silently dropped'] / n:.1%}; refused {total['refused'] / answerable:.1%} of {answerable} answerable "
        f"lines; "
        f"read back with another meaning {total['asked back wrong'] / n:.1%}"
    )
    kinds = Counter((line.meaning[1:], t.error_kind) for line, t, _ in results if line.meaning.startswith("!"))
    print(
        "error kinds of the must-not-act lines: "
        + ", ".join(f"{w} -> {g}: {k}" for (w, g), k in sorted(kinds.items(), key=str))
    )
    if args.show_errors:
        for line, tr, v in results:
            if v not in ("right", "confirmed"):
                got = tr.expression if tr.ok else f"rejected ({tr.error_kind}): {tr.error}"
                print(f"  [{v}] {line.world} {line.text!r} -> {got} (want {line.meaning})")


def agreement(args) -> None:
    """Every threshold of the agreement rule on the chosen outside lines: a differing reading is acted on at once
    when the support of the reader's reading reaches the threshold, else read back."""
    from dataclasses import replace

    from robotask.core.language.agreement import THRESHOLDS
    from robotask.core.language.outside import judge, verdict

    lines, translators = _chosen(args)
    chosen = {w: t.agreement_threshold for w, t in translators.items()}
    for t in translators.values():
        t.agreement_threshold = 0.0  # every differing reading gets its support
    results, _ = judge(translators, lines)
    answerable = sum(1 for line in lines if not line.meaning.startswith("!"))
    print(
        f"{len(lines)} lines ({answerable} answerable); chosen thresholds: "
        + ", ".join(f"{w} {v:.3f}" for w, v in chosen.items())
    )
    print(f"{'threshold':>9s} {'at once':>8s} {'read back':>9s} {'confidently wrong':>17s} {'asked back wrong':>16s}")
    # under threshold 0 a differing reading is read back only for another reason (a clipped word, words left out):
    # it stays read back at every threshold
    forced = {id(tr) for _, tr, _ in results if tr.confirm}
    for threshold in THRESHOLDS:
        verdicts = []
        for line, tr, _ in results:
            if tr.support is not None and id(tr) not in forced:
                tr = replace(tr, confirm=tr.support < threshold)
            verdicts.append(verdict(line, tr))
        at_once = sum(v == "right" for (line, _, _), v in zip(results, verdicts) if not line.meaning.startswith("!"))
        back = sum(v in ("confirmed", "asked back wrong") for v in verdicts)
        print(
            f"{threshold:9.3f} {at_once / answerable:8.1%} {back / len(lines):9.1%} "
            f"{verdicts.count('confidently wrong') / len(lines):17.1%} "
            f"{verdicts.count('asked back wrong') / len(lines):16.1%}"
        )


if __name__ == "__main__":
    main()
