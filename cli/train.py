"""`robotask train values|translator`: produce the artifacts shipped under models/."""

from __future__ import annotations

import dataclasses
import json
import signal
import time
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.console import Console

from robotask.cli.config_options import config_parameters, with_parameters
from robotask.cli.errors import EXIT_INTERRUPTED, UsageError, guarded
from robotask.cli.options import (
    Command,
    World,
    WorldName,
    _choices,
    check_output_dir,
    check_world,
    path_option,
    value,
)
from robotask.cli.progress import progress_bar
from robotask.cli.text import shown
from robotask.core.artifacts import is_occupied, may_replace
from robotask.core.backends import torch_backend
from robotask.core.language.config import TRANSLATOR_RANGES, TranslatorConfig
from robotask.core.spec import WorldSpec
from robotask.core.training.config import LIMITS, REPLAY_FRACTIONS, TrainConfig
from robotask.core.values.nets import ARCHS, NETWORK_RANGES, NetworkConfig

if TYPE_CHECKING:
    from typing import Any

    from robotask.core.language.training import TranslatorProgress
    from robotask.core.training.loop import Progress

train_app = typer.Typer(
    rich_markup_mode=None,
    help="Train the value functions or the translator of a world.\n\n\b\nExamples:\n  robotask train values --world "
    "two\n  robotask train translator --world two",
    no_args_is_help=True,
)


def _run_folder(kind: str, world: str) -> Path:
    """A new folder for a training run: runs/<kind>-<world>-<time> (never models/)."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = Path("runs") / f"{kind}-{world}-{stamp}"
    n = 1
    while path.exists():
        n += 1
        path = Path("runs") / f"{kind}-{world}-{stamp}-{n}"
    return path


def _out_option(kind: str) -> Any:
    """The --out option of a training of ``kind`` (values, translator, doors)."""
    return path_option(
        "--out",
        "DIR",
        f"Output folder (default: a new runs/{kind}-<world>-<time>; an existing artifact needs --overwrite).",
    )


def _overwrite_option(what: str, measure: str) -> Any:
    """The --overwrite option: an existing artifact is replaced only by a better one (by ``measure``)."""
    return typer.Option(
        False,
        "--overwrite",
        help=f"Let --out name an existing {what}: it is replaced only by one whose {measure} is at least as high.",
    )


def _target(out: Path | None, overwrite: bool, kind: str, world: str) -> Path:
    """Where a training of ``kind`` writes: ``--out`` (refused before any work where it cannot be written, or holds
    an artifact without --overwrite), else a new run folder."""
    if out is not None:
        check_output_dir(out.parent, "--out")
        if is_occupied(out) and not overwrite:
            raise UsageError(f"--out {out} already exists: choose a new folder, or add --overwrite")
    return out or _run_folder(kind, world)


SKIPPED = {"world", "rewards", "network"}
"""TrainConfig fields without an option: the world has its own; the extended rewards are the thesis'."""
RENAMED = {"env_steps": "steps", "warmup_steps": "warmup", "final_eval_episodes": "final-episodes"}


def _train_parameters():
    arch = _choices("ArchName", ARCHS)
    return config_parameters(TrainConfig, skip=SKIPPED, rename=RENAMED, limits=LIMITS) + config_parameters(
        NetworkConfig, skip={"gamma"}, choices={"arch": arch}, limits=NETWORK_RANGES
    )


def train_values_cmd(
    world: WorldName = World,
    out: Path = _out_option("values"),
    overwrite: bool = typer.Option(
        False,
        "--overwrite",
        help="Let --out name an existing artifact: it is replaced only by a network whose evaluated lowest task is at "
        "least as good (else the new one goes to runs/).",
    ),
    **settings,
) -> None:
    """Learn the extended value functions of every base task of a world with deep Q-learning from the RGB frame.

    Every setting of the run has an option (generated from the training configuration, with its default); the
    folder gets values.safetensors and a manifest.json (config, world specification, seed, versions, environment
    steps, wall time, per-task success, SHA-256 checksums). Ctrl-C stops training: the better of the best evaluated
    checkpoint and the current network gets a short evaluation (--eval-episodes per task) and is saved by the rules
    of --out (nothing is saved before the first update); the exit code is then 130. A second Ctrl-C stops at once
    and saves nothing.

    \b
    Examples:
      robotask train values --world two --steps 160000 --threads 1
      robotask train values --world two --init-from runs/vin2-two \\
          --out models/values-two --overwrite
      robotask train values --world two --room 8 --steps 20000 --out runs/room8
    """
    config = _values_config(check_world(world), settings)
    run = _run_folder("values", config.world)
    if out is not None:
        check_output_dir(out.parent, "--out")  # train_values refuses an existing artifact without --overwrite
    result = _train_with_bar(config, out or run, overwrite, run if out is not None else None)
    console = Console(stderr=True)
    console.print(shown(result.note) + ".")
    if result.manifest is not None:
        m = result.manifest
        console.print(f"  {m['env_steps']} env steps, {m['updates']} updates, {m['wall_time_s']} s")
        for token, rate in (m["metrics"]["base_task_success"] or {}).items():
            console.print(f"  {token:16s} {rate:.1%}")
    if result.interrupted:
        raise typer.Exit(EXIT_INTERRUPTED)


def _values_config(world: str, settings: dict):
    """The training configuration of the options, checked where the options' own ranges cannot tell."""
    network_names = {f.name for f in dataclasses.fields(NetworkConfig)}
    network = NetworkConfig(**{k: value(v) for k, v in settings.items() if k in network_names})
    config = TrainConfig(
        world=world, network=network, **{k: value(v) for k, v in settings.items() if k not in network_names}
    )
    config.init_from = str(config.init_from) if config.init_from else None
    if config.other_tasks == -1:
        config.other_tasks = None
    if sum(getattr(config, name) for name in REPLAY_FRACTIONS) > 1:
        names = ", ".join("--" + name.replace("_", "-") for name in REPLAY_FRACTIONS)
        raise UsageError(f"{names} are shares of one batch: together they must be at most 1")
    if config.greedy_envs > config.n_envs:
        raise UsageError(f"--greedy-envs must be between 0 and --n-envs ({config.n_envs})")
    WorldSpec(world, config.room, config.distractors, config.budget)  # InvalidInput where they do not fit
    if config.init_from is not None:
        init_from = Path(config.init_from)
        if not (init_from / "manifest.json").is_file():
            raise UsageError(f"--init-from {init_from}: no value-function artifact there (expected manifest.json)")
        try:
            config.network = NetworkConfig(**json.loads((init_from / "manifest.json").read_text())["network"])
        except (ValueError, KeyError, TypeError) as exc:
            raise UsageError(f"--init-from {init_from}: not a value-function manifest ({exc})") from None
        if config.network.gamma != config.rewards.gamma:
            raise UsageError(f"--init-from {init_from}: its network's discount is not {config.rewards.gamma}")
    return config


def _train_with_bar(config: TrainConfig, out: Path, overwrite: bool, fallback: Path | None) -> Any:
    """Train under a progress bar; the first Ctrl-C stops training and keeps what it has, a second stops at once."""
    torch_backend("training", "")
    from robotask.core.training import train_values  # torch: off the path of `train --help`

    console = Console(stderr=True)
    stop = {"flag": False}

    def on_sigint(signum: int, frame: object) -> None:  # first Ctrl-C: finish cleanly; second: default behaviour
        stop["flag"] = True
        signal.signal(signal.SIGINT, signal.default_int_handler)
        console.print(
            "[yellow]stopping: evaluating what training has so far (Ctrl-C again: stop at once, save nothing)..."
        )

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        with progress_bar(console, status=True) as bar:
            task = bar.add_task(f"values {config.world}", total=config.env_steps, status="")
            state = {"success": ""}

            def on_progress(p: Progress) -> None:
                if p.success:
                    worst = min(p.success, key=p.success.get)
                    state["success"] = (
                        f"mean {sum(p.success.values()) / len(p.success):.1%}, min {p.success[worst]:.1%} ({worst})"
                    )
                    console.log(
                        f"{p.env_steps} steps, {p.updates} updates: "
                        + ", ".join(f"{k[7:]} {v:.1%}" for k, v in p.success.items())
                        + f"; |Q - exact| {p.value_error:.3f}"
                    )
                bar.update(
                    task, completed=p.env_steps, status=f"eps {p.epsilon:.2f} loss {p.loss:.4f} {state['success']}"
                )

            def on_status(text: str) -> None:
                bar.update(task, status=text)

            return train_values(
                config,
                out,
                on_progress,
                should_stop=lambda: stop["flag"],
                overwrite=overwrite,
                fallback=fallback,
                on_status=on_status,
            )
    finally:
        signal.signal(signal.SIGINT, previous)


train_app.command("values", cls=Command, short_help="Learn the value functions of every base task.")(
    guarded(with_parameters(train_values_cmd, _train_parameters()))
)


def _limits(name: str) -> dict:
    """A translator setting's range as Typer's min and max (:data:`TRANSLATOR_RANGES`)."""
    allowed = TRANSLATOR_RANGES[name]
    return {"min": allowed.lo, "max": allowed.hi}


@train_app.command("translator", cls=Command, short_help="Train the T5 translator of a world.")
@guarded
def train_translator_cmd(
    world: WorldName = World,
    out: Path = _out_option("translator"),
    overwrite: bool = _overwrite_option("translator", "held-out exact match"),
    seed: int = typer.Option(
        0, "--seed", metavar="N", **_limits("seed"), help="Seed of the corpus, initialisation and batching."
    ),
    steps: int = typer.Option(
        None,
        "--steps",
        metavar="N",
        **_limits("steps"),
        help="Supervised steps (default: the shipped configuration's).",
    ),
    rl_steps: int = typer.Option(None, "--rl-steps", metavar="N", **_limits("rl_steps"), help="RL fine-tuning steps."),
    n_train: int = typer.Option(
        None, "--train-examples", metavar="N", **_limits("n_train"), help="Generated training examples."
    ),
    n_grammar: int = typer.Option(
        None,
        "--grammar-examples",
        metavar="N",
        **_limits("n_grammar"),
        help="Generated examples of the grammar's families (negation, disjunction, conditions, hedges) on top; 0 "
        "leaves "
        "them out.",
    ),
    threads: int = typer.Option(
        0, "--threads", metavar="N", min=0, max=256, help="torch threads (0: torch's default)."
    ),
) -> None:
    """Train the T5 translator of a world on a generated corpus (supervised, then RL fine-tuning), calibrate its
    confidence threshold on held-out templates, and write model.safetensors plus manifest.json.

    \b
    Examples:
      robotask train translator --world two --threads 2
      robotask train translator --world three --out models/translator-three \\
          --overwrite
      robotask train translator --world two --grammar-examples 0
          (the template corpus alone)
    """
    torch = torch_backend("training", "")
    from robotask.core.language.training import train_translator  # torch (and transformers)

    world = check_world(world)
    config = TranslatorConfig(world=world, seed=seed)
    for name, given in (("steps", steps), ("rl_steps", rl_steps), ("n_train", n_train), ("n_grammar", n_grammar)):
        if given is not None:
            setattr(config, name, given)
    if threads:
        torch.set_num_threads(threads)
    target = _target(out, overwrite, "translator", world)
    console = Console(stderr=True)
    with progress_bar(console, status=True) as bar:
        sup = bar.add_task("supervised", total=config.steps, status="")
        rl = bar.add_task("RL fine-tuning", total=max(1, config.rl_steps), status="")

        def on_progress(p: TranslatorProgress) -> None:
            if p.phase == "supervised":
                bar.update(sup, completed=p.step, status=f"loss {p.loss:.4f}")
            elif p.phase == "rl":
                bar.update(sup, completed=config.steps)
                bar.update(rl, completed=p.step, status=f"mean reward {p.loss:+.2f}")
            else:
                bar.update(sup, completed=config.steps)
                bar.update(rl, completed=max(1, config.rl_steps))

        translator = train_translator(config, on_progress)
    m = translator.manifest["metrics"]
    better, old = may_replace(target, "held_out_exact_match", m["held_out_exact_match"])
    if not better:
        target = _run_folder("translator", world)
        console.print(
            f"kept {shown(out)}: the new held-out exact match {m['held_out_exact_match']:.2%} is below its {old:.2%}"
        )
    translator.save(target)
    console.print(
        f"saved {shown(target)}: held-out exact match {m['held_out_exact_match']:.2%}, "
        f"threshold {m['confidence_threshold']:.3f}, {translator.manifest['wall_time_s']} s"
    )
    for family, acc in m["held_out_by_family"].items():
        console.print(f"  {family:21s} {acc:.2%}")
    console.print(
        f"agreement threshold {m['agreement_threshold']:.3f} (the support of the reader's reading from which "
        "a differing reading is acted on without a read-back)"
    )


@train_app.command("doors", cls=Command, short_help="Learn the door reader of a world from minigrid transitions.")
@guarded
def train_doors_cmd(
    world: WorldName = World,
    out: Path = _out_option("doors"),
    overwrite: bool = _overwrite_option("door reader", "lowest accuracy over the probes"),
    seed: int = typer.Option(0, "--seed", metavar="N", min=0, help="Seed of the initialisation."),
    updates: int = typer.Option(
        3000, "--updates", metavar="N", min=1, max=1_000_000, help="Full-batch updates over every probe."
    ),
) -> None:
    """Learn the door reader: the part of the value functions' map that reads door cells (a door, entered now,
    opened by a toggle with what is held). Every cell a layout holds is put in front of the agent in a minigrid
    room with every thing it can hold, and what a step, a toggle and a step, and a pickup do there are the labels.
    Writes doors.safetensors and a manifest.json (config, seed, metrics, versions, SHA-256 checksums). One thread;
    the same seed gives the same weights.

    \b
    Examples:
      robotask train doors --world two
      robotask train doors --world two --out models/doors-two --overwrite
    """
    torch = torch_backend("training", "")
    from robotask.core.training.doors import DoorTraining, train_doors  # torch

    world = check_world(world)
    target = _target(out, overwrite, "doors", world)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    console = Console(stderr=True)
    try:
        with console.status(f"probing minigrid and training the {world}-attribute world's door reader"):
            trained = train_doors(DoorTraining(world=world, seed=seed, updates=updates))
    finally:
        torch.set_num_threads(threads)
    m = trained.manifest["metrics"]
    better, old = may_replace(target, "lowest_accuracy", m["lowest_accuracy"])
    if not better:
        target = _run_folder("doors", world)
        console.print(f"kept {shown(out)}: the new lowest accuracy {m['lowest_accuracy']:.2%} is below its {old:.2%}")
    manifest = trained.save(target)
    console.print(
        f"saved {shown(target)}: {manifest['probes']} probes, doors read right {m['door_accuracy']:.2%}, on doors a "
        f"step {m['passable_accuracy_on_doors']:.2%} and a toggle {m['opens_accuracy_on_doors']:.2%}, "
        f"{manifest['wall_time_s']} s"
    )
