"""The imports robotask defers (an import inside a function), each with the time it saves, measured.

Every function-local import of the package (outside tests) is a row of ``docs/imports.md``; ``tests/test_imports.py``
checks that the rows and the code agree. The time a deferral saves is what a process that has imported the module
holding it pays more to run the deferred import statement too: the fastest of ``--runs`` fresh interpreters each way,
``import OWNER`` against ``import OWNER; STATEMENT``, run in turns. robotask's modules are compiled first, as an
installed wheel has them. Writes the page with ``--write``, else prints it.

    python bench/deferred_imports.py [--runs 9] [--write]
"""

from __future__ import annotations

import argparse
import ast
import compileall
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "imports.md"
PARTS = ("cli", "core", "profiles")
"""The package's code (tests, benches and CI scripts are not part of it)."""


@dataclass(frozen=True)
class Deferral:
    """One import inside a function: where it is and what it imports."""

    path: str
    function: str
    module: str
    statement: str
    """The import statement as written (what the saving is measured with)."""

    @property
    def owner(self) -> str:
        """The module that holds the deferral, as it is imported."""
        dotted = self.path.removesuffix(".py").replace("/", ".").removesuffix(".__init__")
        return f"robotask.{dotted}"


def deferrals(root: Path = ROOT) -> list[Deferral]:
    """Every import statement inside a function of the package, in file and line order."""
    found = []
    for part in PARTS:
        for path in sorted((root / part).rglob("*.py")):
            tree = ast.parse(path.read_text(), str(path))
            for fn in ast.walk(tree):
                if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    continue
                for node in ast.walk(fn):
                    if isinstance(node, ast.Import):
                        names = [a.name for a in node.names]
                    elif isinstance(node, ast.ImportFrom):
                        base = node.module or ""
                        names = [f"{base}.{a.name}" if _is_module(base, a.name) else base for a in node.names]
                    else:
                        continue
                    for name in dict.fromkeys(names):
                        where = str(path.relative_to(root))
                        found.append((where, node.lineno, Deferral(where, fn.name, name, ast.unparse(node))))
    return [d for _, _, d in sorted(found, key=lambda x: (x[0], x[1]))]


def _is_module(package: str, name: str) -> bool:
    """``from package import name`` imports a module (``from robotask.cli import conversation``)?"""
    return package.startswith("robotask") and (ROOT / Path(*package.split(".")[1:]) / f"{name}.py").exists()


def rows_of_page(text: str) -> list[tuple[str, str, str]]:
    """The (file, function, module) of every row of the page's table."""
    rows = []
    for line in text.splitlines():
        cells = [c.strip().strip("`") for c in line.strip().strip("|").split("|")]
        if line.startswith("| `") and len(cells) >= 3:
            rows.append((cells[0], cells[1], cells[2]))
    return rows


def _seconds(code: str) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
    return time.perf_counter() - t0


def saving_ms(owner: str, statement: str, runs: int) -> float:
    """Extra milliseconds of running the import ``statement`` in a process that has imported ``owner``: the fastest
    of ``runs`` starts each way (the least disturbed by whatever else the machine does)."""
    plain, both = f"import {owner}", f"import {owner}; {statement}"
    a, b = [], []
    for i in range(runs + 1):
        ta, tb = _seconds(plain), _seconds(both)
        if i:  # the first turn fills the file cache
            a.append(ta)
            b.append(tb)
    return 1000 * (min(b) - min(a))


WHY = {
    "robotask.core.import_hooks": "before it, nothing of robotask's is imported, so that Ctrl-C is caught from the "
    "first instruction",
    "robotask.cli.app": "the commands load inside the block that turns Ctrl-C into one line and exit 130",
    "robotask.cli.options": "`robotask --help` lists the commands without their options (rich, the rules)",
    "robotask.cli.conversation": "the world (minigrid), the loop and the models, off `--help`",
    "robotask.cli.eval_run": "the evaluation loop and the worlds, off `eval --help`",
    "robotask.cli.babyai_run": "the levels, the agent and the bot, off `babyai --help`",
    "robotask.core.world": "minigrid, off `--help` and the commands that draw no scene",
    "robotask.core.values": "the world (minigrid), off `translate`, which loads no value functions",
    "robotask.core.language.model": "the translator, off the commands that load no translator",
    "robotask.cli.models": "the value functions and the translator, off `translate --help`",
    "rich.markup": "rich, off `translate`, which prints plain text",
    "robotask.core.training": "torch, off `train --help` (and checked first: one line where torch is missing)",
    "robotask.core.language.training": "torch and transformers, off `train --help`",
    "robotask.core.training.doors": "torch and minigrid, off `train --help`",
    "torch": "the optional torch backend: only with `--backend torch` or training",
    "wordfreq": "its word list, only when a word is unknown and a spelling is looked for",
    "robotask.core.language.t5_lite": "torch: only with `--backend torch` or training",
    "transformers": "only for a user's own T5 checkpoint (`--checkpoint`)",
    "numpy": "only when there is a household prior to fit, off `profile` and `--help`",
    "gymnasium": "registering the gymnasium ids costs nothing until gymnasium is imported",
    "robotask.core.values.nets.torch_inference": "torch: only with `--backend torch` or training",
    "safetensors.numpy": "numpy, off the commands that only find artifacts",
    "safetensors.torch": "torch: only with `--backend torch` or training",
    "matplotlib": "the optional plots extra, only when plots are drawn",
    "matplotlib.pyplot": "the optional plots extra, only when plots are drawn",
}
"""Why each module is deferred, by the module deferred."""


def page(runs: int) -> str:
    rows = []
    for d in deferrals():
        ms = saving_ms(d.owner, d.statement, runs)
        rows.append(f"| `{d.path}` | `{d.function}` | `{d.module}` | {WHY.get(d.module, '')} | {ms:.0f} |")
    return "\n".join(
        [
            "# Deferred imports",
            "",
            "Imports are at the top of each module, except these, each deferred to a function because it is heavy and",
            "a start-up path does without it (or, for the entry point, so that Ctrl-C is caught from the first",
            "instruction). *Saves* is what importing the deferred module costs a process that has imported the module",
            "holding the deferral (the fastest of fresh interpreters each way, milliseconds); a module that another",
            "path imports anyway costs nothing there. Regenerated by `python bench/deferred_imports.py --write` (in",
            "`bench/figures.sh`); `tests/test_imports.py` checks that this table and the code agree.",
            "",
            "| file | function | deferred import | why | saves (ms) |",
            "|---|---|---|---|---|",
            *rows,
            "",
            f"{len(rows)} deferred imports.",
            "",
        ]
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=9)
    ap.add_argument("--write", action="store_true", help=f"write {PAGE.relative_to(ROOT)}")
    args = ap.parse_args()
    for part in PARTS:
        compileall.compile_dir(str(ROOT / part), quiet=1)
    text = page(args.runs)
    if args.write:
        PAGE.write_text(text)
        print(f"wrote {PAGE}")
    else:
        print(text)


if __name__ == "__main__":
    main()
