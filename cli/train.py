"""`robotask train values|translator`: produce the artifacts shipped under models/."""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from robotask.cli.errors import EXIT_INTERRUPTED, UsageError, guarded
from robotask.core.artifacts import is_occupied, recorded_metric
from robotask.cli.options import Command, ArchName, WorldName, value, FRACTION, NONNEGATIVE, PATH, POSITIVE, World, check_output_dir, check_world

train_app = typer.Typer(rich_markup_mode=None, help="Train the value functions or the translator of a world.\n\n\b\nExamples:\n  robotask train values --world two\n  robotask train translator --world two", no_args_is_help=True)


def _run_folder(kind: str, world: str) -> Path:
    """A new folder for a training run: runs/<kind>-<world>-<time> (never models/)."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = Path("runs") / f"{kind}-{world}-{stamp}"
    n = 1
    while path.exists():
        n += 1
        path = Path("runs") / f"{kind}-{world}-{stamp}-{n}"
    return path


def _bar(console: Console) -> Progress:
    return Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
        TimeRemainingColumn(), TextColumn("{task.fields[status]}"), console=console,
    )


@train_app.command("values", cls=Command)
@guarded
def train_values_cmd(
    world: WorldName = World,
    out: Path = typer.Option(None, "--out", metavar="DIR", parser=PATH, help="Output folder (default: a new runs/values-<world>-<time>; an existing artifact needs --overwrite)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Let --out name an existing artifact: it is replaced only by a network whose evaluated lowest task is at least as good (else the new one goes to runs/)."),
    seed: int = typer.Option(0, "--seed", metavar="N", min=0, help="Seed of scenes, exploration, initialisation and replay."),
    steps: int = typer.Option(1_000_000, "--steps", metavar="N", min=1, help="Environment steps in total, all base tasks together."),
    eval_every: int = typer.Option(2000, "--eval-every", metavar="N", min=1, help="Network updates between greedy evaluations."),
    eval_episodes: int = typer.Option(200, "--eval-episodes", metavar="N", min=1, help="Episodes per base task in each periodic evaluation (and in the short evaluation of an interrupted run)."),
    final_episodes: int = typer.Option(1000, "--final-episodes", metavar="N", min=1, help="Episodes per base task in the final evaluation."),
    tile_size: int = typer.Option(8, "--tile-size", metavar="PIXELS", min=1, max=64, help="Pixels per cell of the RGB frame the network sees."),
    arch: ArchName = typer.Option(ArchName("value-iteration"), "--arch", help="Network: 'value-iteration' (a learned map and a Bellman recurrence over it) or 'egocentric' (an agent-centred MLP)."),
    iterations: int = typer.Option(16, "--iterations", metavar="N", min=2, max=1024, help="value-iteration: steps of the recurrence (the longest path it plans)."),
    cell_features: int = typer.Option(None, "--cell-features", metavar="N", min=1, help="Features the encoder reads per cell (default: 32 for value-iteration, 16 for egocentric)."),
    stop_success: float = typer.Option(None, "--stop-success", metavar="RATE", parser=NONNEGATIVE, help="Stop once every base task reaches this greedy success in a periodic evaluation (default 0.995; above 1: never)."),
    model_loss: float = typer.Option(None, "--model-loss", metavar="WEIGHT", parser=NONNEGATIVE, help="value-iteration: weight of the loss on what transitions show of the map (default 1)."),
    other_tasks: int = typer.Option(None, "--other-tasks", metavar="N", help="value-iteration: tasks trained per goal besides those it belongs to (default 1; -1: all)."),
    threads: int = typer.Option(0, "--threads", metavar="N", min=0, max=256, help="torch threads (0: torch's default)."),
    warmup: int = typer.Option(1000, "--warmup", metavar="N", min=0, help="Random-action steps before learning starts."),
    init_from: Path = typer.Option(None, "--init-from", metavar="DIR", parser=PATH, help="Continue from this artifact's weights (and its network: --arch, --iterations and --cell-features are taken from it)."),
    lr: float = typer.Option(None, "--lr", metavar="RATE", parser=POSITIVE, help="Starting learning rate (default: the shipped configuration's)."),
    eps_start: float = typer.Option(None, "--eps-start", metavar="RATE", parser=FRACTION, help="Starting exploration rate (default 1.0)."),
    eps_end: float = typer.Option(None, "--eps-end", metavar="RATE", parser=FRACTION, help="Exploration rate after annealing (default 0.1)."),
    lr_final: float = typer.Option(None, "--lr-final", metavar="RATE", parser=POSITIVE, help="Learning rate at the end of the cosine schedule (default 1e-5)."),
    noop_fraction: float = typer.Option(None, "--noop-fraction", metavar="SHARE", parser=FRACTION, help="Share of each batch from transitions that left the agent in place (default 0.1)."),
    revisit_fraction: float = typer.Option(None, "--revisit-fraction", metavar="SHARE", parser=FRACTION, help="Share of each batch from transitions out of a pose the episode had been at before (default 0)."),
    greedy_envs: int = typer.Option(None, "--greedy-envs", metavar="N", help="Parallel environments that act without exploration once it has annealed (default 0 of 16)."),
    batch_size: int = typer.Option(None, "--batch-size", metavar="N", help="Replayed states per update (default 64)."),
    goals_per_state: int = typer.Option(None, "--goals-per-state", metavar="N", help="Goals trained per replayed state (default 8)."),
    twin_goals: bool = typer.Option(True, "--twin-goals/--no-twin-goals", help="Fill each state's goals with absent goals one attribute away from an object in view, or with random ones."),
    all_actions: bool = typer.Option(True, "--all-actions/--taken-action", help="Train every action of each replayed state (the world stepped once per action from it), or only the action taken."),
) -> None:
    """Learn the extended value functions of every base task of a world with deep Q-learning from the RGB frame.

    The folder gets values.safetensors and a manifest.json (config, seed, versions, environment steps, wall time,
    per-task success, SHA-256 checksums). Ctrl-C stops training: the better of the best evaluated checkpoint and
    the current network gets a short evaluation (--eval-episodes per task) and is saved by the rules of --out
    (nothing is saved before the first update); the exit code is then 130. A second Ctrl-C stops at once and
    saves nothing.

    \b
    Examples:
      robotask train values --world two --steps 160000 --threads 1
      robotask train values --world two --init-from runs/vin2-two --out models/values-two --overwrite
    """
    from robotask.core.training import TrainConfig, train_values
    from robotask.core.values import NetworkConfig

    world = check_world(world)
    arch = value(arch)  # the Enum, --iterations' and --cell-features' bounds have checked the network options
    network = NetworkConfig(arch=arch, tile_size=tile_size, iterations=iterations,
                            cell_features=cell_features or (32 if arch == "value-iteration" else 16))
    run = _run_folder("values", world)
    if out is not None:
        check_output_dir(out.parent, "--out")  # train_values refuses an existing artifact without --overwrite
    config = TrainConfig(
        world=world, seed=seed, env_steps=steps, eval_every=eval_every, eval_episodes=eval_episodes,
        final_eval_episodes=final_episodes, threads=threads, warmup_steps=warmup,
        network=network, init_from=str(init_from) if init_from else None,
    )
    if lr is not None:
        config.lr = lr
    for name, given in (("eps_start", eps_start), ("eps_end", eps_end), ("noop_fraction", noop_fraction),
                        ("revisit_fraction", revisit_fraction)):
        if given is not None:
            setattr(config, name, given)
    if lr_final is not None:
        config.lr_final = lr_final
    if greedy_envs is not None:
        if not 0 <= greedy_envs <= config.n_envs:
            raise UsageError(f"--greedy-envs must be between 0 and {config.n_envs}")
        config.greedy_envs = greedy_envs
    if batch_size is not None:
        if batch_size <= 0:
            raise UsageError("--batch-size must be positive")
        config.batch_size = batch_size
    if goals_per_state is not None:
        if goals_per_state <= 0:
            raise UsageError("--goals-per-state must be positive")
        config.goals_per_state = goals_per_state
    config.all_actions, config.twin_goals = all_actions, twin_goals
    if stop_success is not None:
        config.stop_success = stop_success
    if model_loss is not None:
        if model_loss < 0:
            raise UsageError("--model-loss must not be negative")
        config.model_loss = model_loss
    if other_tasks is not None:
        if other_tasks < -1:
            raise UsageError("--other-tasks must be -1 (all) or at least 0")
        config.other_tasks = None if other_tasks == -1 else other_tasks
    if init_from is not None:
        if not (init_from / "manifest.json").is_file():
            raise UsageError(f"--init-from {init_from}: no value-function artifact there (expected manifest.json)")
        try:
            config.network = NetworkConfig(**json.loads((init_from / "manifest.json").read_text())["network"])
        except (ValueError, KeyError, TypeError) as exc:
            raise UsageError(f"--init-from {init_from}: not a value-function manifest ({exc})") from None
        if config.network.arch == "value-iteration" and config.network.gamma != config.rewards.gamma:
            raise UsageError(f"--init-from {init_from}: its network's discount is not {config.rewards.gamma}")
    console = Console(stderr=True)
    stop = {"flag": False}

    def on_sigint(signum, frame):  # first Ctrl-C: finish cleanly; second: default behaviour
        stop["flag"] = True
        signal.signal(signal.SIGINT, signal.default_int_handler)
        console.print("[yellow]stopping: evaluating what training has so far (Ctrl-C again: stop at once, save nothing)...")

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        with _bar(console) as bar:
            task = bar.add_task(f"values {world}", total=steps, status="")
            state = {"success": ""}

            def on_progress(p):
                if p.success:
                    worst = min(p.success, key=p.success.get)
                    state["success"] = f"mean {sum(p.success.values()) / len(p.success):.1%}, min {p.success[worst]:.1%} ({worst})"
                    console.log(f"{p.env_steps} steps, {p.updates} updates: " + ", ".join(f"{k[7:]} {v:.1%}" for k, v in p.success.items())
                                + f"; |Q - exact| {p.value_error:.3f}")
                bar.update(task, completed=p.env_steps, status=f"eps {p.epsilon:.2f} loss {p.loss:.4f} {state['success']}")

            def on_status(text: str) -> None:
                bar.update(task, status=text)

            result = train_values(config, out or run, on_progress, should_stop=lambda: stop["flag"],
                                  overwrite=overwrite, fallback=run if out is not None else None, on_status=on_status)
    finally:
        signal.signal(signal.SIGINT, previous)
    console.print(result.note + ".")
    if result.manifest is not None:
        m = result.manifest
        console.print(f"  {m['env_steps']} env steps, {m['updates']} updates, {m['wall_time_s']} s")
        for token, rate in (m["metrics"]["base_task_success"] or {}).items():
            console.print(f"  {token:16s} {rate:.1%}")
    if result.interrupted:
        raise typer.Exit(EXIT_INTERRUPTED)


@train_app.command("translator", cls=Command)
@guarded
def train_translator_cmd(
    world: WorldName = World,
    out: Path = typer.Option(None, "--out", metavar="DIR", parser=PATH, help="Output folder (default: a new runs/translator-<world>-<time>; an existing artifact needs --overwrite)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Let --out name an existing translator: it is replaced only by one whose held-out exact match is at least as high."),
    seed: int = typer.Option(0, "--seed", metavar="N", min=0, help="Seed of the corpus, initialisation and batching."),
    steps: int = typer.Option(None, "--steps", metavar="N", help="Supervised steps (default: the shipped configuration's)."),
    rl_steps: int = typer.Option(None, "--rl-steps", metavar="N", help="RL fine-tuning steps."),
    n_train: int = typer.Option(None, "--train-examples", metavar="N", help="Generated training examples."),
    threads: int = typer.Option(0, "--threads", metavar="N", min=0, max=256, help="torch threads (0: torch's default)."),
) -> None:
    """Train the T5 translator of a world on a generated corpus (supervised, then RL fine-tuning), calibrate its
    confidence threshold on held-out templates, and write model.safetensors plus manifest.json.

    \b
    Examples:
      robotask train translator --world two --threads 2
      robotask train translator --world three --out models/translator-three --overwrite
    """
    import torch

    from robotask.core.language.model import TranslatorConfig
    from robotask.core.language.training import train_translator

    world = check_world(world)
    config = TranslatorConfig(world=world, seed=seed)
    for name, given in (("steps", steps), ("rl_steps", rl_steps), ("n_train", n_train)):
        if given is not None:
            if given < 0 or (name != "rl_steps" and given == 0):
                raise UsageError(f"--{name.replace('_', '-')} must be positive")
            setattr(config, name, given)
    if threads:
        torch.set_num_threads(threads)
    if out is not None:
        check_output_dir(out.parent, "--out")
        if is_occupied(out) and not overwrite:
            raise UsageError(f"--out {out} already exists: choose a new folder, or add --overwrite")
    target = out or _run_folder("translator", world)
    console = Console(stderr=True)
    with _bar(console) as bar:
        sup = bar.add_task("supervised", total=config.steps, status="")
        rl = bar.add_task("RL fine-tuning", total=max(1, config.rl_steps), status="")

        def on_progress(p):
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
    old = recorded_metric(target, "held_out_exact_match") if is_occupied(target) else None
    if old is not None and m["held_out_exact_match"] < old:
        target = _run_folder("translator", world)
        console.print(f"kept {out}: the new held-out exact match {m['held_out_exact_match']:.2%} is below its {old:.2%}")
    translator.save(target)
    console.print(f"saved {target}: held-out exact match {m['held_out_exact_match']:.2%}, "
                  f"threshold {m['confidence_threshold']:.3f}, {translator.manifest['wall_time_s']} s")
    for family, acc in m["held_out_by_family"].items():
        console.print(f"  {family:12s} {acc:.2%}")

