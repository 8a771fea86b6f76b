"""BabyAI's own single-room levels as the outside judge: their missions, their verifier (success = the level's own
reward), their step budget, and minigrid's BabyAIBot on the same seeds as the yardstick.

Ground truth (the verifier's objects, the exact planner) is used here only to judge and to report the shortest
path; the agent decides from its learned values (:mod:`robotask.core.loop.agent`).
"""

from __future__ import annotations

import contextlib
import difflib
import io
import multiprocessing
import os
import signal
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from statistics import mean
from typing import Any

import gymnasium as gym
import minigrid  # noqa: F401  (registers the BabyAI levels)
from minigrid.utils.baby_ai_bot import BabyAIBot

from robotask.core.attributes import vocabulary
from robotask.core.errors import InvalidInput
from robotask.core.language.task import Verb
from robotask.core.loop.agent import Refusal
from robotask.core.planner import optimal_steps
from robotask.core.world import UnsupportedRoom, layout_of_grid

LEVELS = (
    "GoToRedBallGrey",
    "GoToRedBall",
    "GoToRedBallNoDists",
    "GoToRedBlueBall",
    "GoToObj",
    "GoToObjS4",
    "GoToObjS6",
    "GoToLocal",
    "GoToLocalS5N2",
    "GoToLocalS6N2",
    "GoToLocalS6N3",
    "GoToLocalS6N4",
    "GoToLocalS7N4",
    "GoToLocalS7N5",
    "GoToLocalS8N2",
    "GoToLocalS8N3",
    "GoToLocalS8N4",
    "GoToLocalS8N5",
    "GoToLocalS8N6",
    "GoToLocalS8N7",
    "PickupDist",
    "PickupLoc",
    "PutNextLocal",
    "PutNextLocalS5N3",
    "PutNextLocalS6N4",
    "OneRoomS8",
    "OneRoomS12",
    "OneRoomS16",
    "OneRoomS20",
)
"""Every single-room BabyAI level that minigrid registers with box / ball / key objects only: what the agent
plays reading the whole grid (``--all --observe grid``)."""


def _registered(debug: bool) -> tuple[str, ...]:
    names = (k.removeprefix("BabyAI-").rsplit("-v", 1)[0] for k in gym.registry if k.startswith("BabyAI-"))
    return tuple(n for n in dict.fromkeys(names) if n.endswith("Debug") == debug)


ALL_LEVELS = _registered(debug=False)
"""Every BabyAI level minigrid registers but the ``Debug`` variants: what the agent plays from its views
(``--all``)."""
STRICT_LEVELS = _registered(debug=True)
"""The ``Debug`` variants: strict copies of levels (a wrong door opened or object picked up fails the episode),
played with ``--all --strict``."""


class UnsupportedLevel(InvalidInput):
    """A level that is not registered, or not one room of box / ball / key objects."""


def level_id(name: str) -> str:
    """The registered gymnasium id of a level given as ``GoToLocal``, ``BabyAI-GoToLocal`` or its full id."""
    short = name.removeprefix("BabyAI-")
    for candidate in (name, f"BabyAI-{short}", *(f"BabyAI-{short.rsplit('-v', 1)[0]}-v{v}" for v in (0, 1))):
        if candidate in gym.registry:
            return candidate
    close = difflib.get_close_matches(short, ALL_LEVELS + STRICT_LEVELS, n=3, cutoff=0.6)
    if close:
        raise UnsupportedLevel(f"unknown BabyAI level {name!r}: did you mean {' or '.join(close)}?")
    raise UnsupportedLevel(f"unknown BabyAI level {name!r}: choose from {', '.join(ALL_LEVELS)} (or --all)")


def _quiet() -> contextlib.AbstractContextManager[Any]:
    """Silence a level's own prints while it samples ("Sampling rejected: unreachable object ...")."""
    return contextlib.redirect_stdout(io.StringIO())


def make(level: str) -> Any:
    """The level's environment (minigrid's own)."""
    return gym.make(level_id(level), disable_env_checker=True)


SEEN_TYPES = ("wall", "door", "key", "ball", "box")
"""What the agent can tell apart in its views (besides floor): the rooms, mazes, doors and objects of BabyAI."""


def check_level(level: str, observe: str = "grid") -> str:
    """The level's id, after checking that robotask can play it: from its views, any level of walls, doors and
    box / ball / key objects; reading the whole grid, one room of box / ball / key objects."""
    name = level_id(level)
    env = make(name)
    with _quiet():
        env.reset(seed=0)
    grid = env.unwrapped.grid
    if observe == "view":
        kinds = {cell.type for cell in grid.grid if cell is not None} - set(SEEN_TYPES)
        if kinds:
            raise UnsupportedLevel(
                f"{name}: it holds {' and '.join(sorted(kinds))}: robotask plays rooms and mazes of walls, doors, "
                "boxes, balls and keys"
            )
        return name
    try:
        layout_of_grid(grid, vocabulary("two"))
    except UnsupportedRoom as exc:
        raise UnsupportedLevel(f"{name}: {exc}; play it from the agent's views (--observe view)") from None
    return name


@dataclass
class Episode:
    """One episode of a level: enough to replay it in the level itself (its seed, then ``actions``)."""

    level: str
    seed: int
    mission: str
    actions: list[int] = field(default_factory=list)
    success: bool = False
    steps: int = 0
    refused: str | None = None
    """Why the agent did not act (its reason kind), None when it acted."""
    message: str | None = None
    shortest: int | None = None
    """The fewest actions that complete the mission (the exact planner; pick up and go to only)."""
    bot_success: bool = False
    bot_steps: int = 0
    decision_ms: list[float] = field(default_factory=list)
    observe: str = "grid"
    """What the agent read: its own views ('view') or the whole grid ('grid')."""
    generated: bool = True
    """False: minigrid's level generator did not build this seed within :data:`RESET_SECONDS` (neither the agent
    nor the bot played it; left out of every rate)."""


def _shortest(env: Any, verb: Any) -> int | None:
    base = env.unwrapped
    instr = base.instrs
    desc = getattr(instr, "desc", None)
    if desc is None or verb not in (Verb.PICK_UP, Verb.GO_TO):
        return None
    blocked = {
        (x, y) for x in range(base.grid.width) for y in range(base.grid.height) if base.grid.get(x, y) is not None
    }
    start = (int(base.agent_pos[0]), int(base.agent_pos[1]), int(base.agent_dir))
    # the verifier's matches of "a grey object" include the grey walls: only the objects count
    targets = [tuple(p) for p in desc.obj_poss if base.grid.get(*p) is not None and base.grid.get(*p).type != "wall"]
    steps = optimal_steps(start, blocked, targets, size=base.grid.width)
    if steps is None:
        return None
    return max(1, steps - 1) if verb is Verb.GO_TO else steps


OBSERVE = ("view", "grid")
"""What the agent reads: its own 7x7 views (what a BabyAI agent is given) or the whole grid (privileged)."""


def play(agent: Any, level: str, seed: int, observe: str = "grid") -> Episode:
    """One episode of ``level`` from ``seed``: the agent from the level's own mission (from its own views, or
    reading the whole grid), then the bot on the same seed; success is the level's own reward (its verifier)."""
    env = make(level)
    try:
        obs = _reset(env, seed)
    except _OutOfTime as exc:
        return Episode(level, seed, "", observe=observe, generated=False, message=str(exc))
    ep = Episode(level, seed, obs["mission"], observe=observe)
    if observe == "view":
        _play_from_views(agent, env, obs, ep)
        ep.bot_success, ep.bot_steps = _bot(level, seed)
        return ep
    plan = None
    try:
        plan = agent.start(env, ep.mission)
        ep.shortest = _shortest(env, plan.task.verb)
        reward = 0.0
        while not plan.done:
            obs, reward, terminated, truncated, _ = env.step(plan.act())
            plan.observe(terminated, truncated)  # the loop decides its next action here
        ep.actions, ep.success, ep.steps = plan.actions, reward > 0, len(plan.actions)
        ep.decision_ms = plan.decision_ms[: len(plan.actions)]
    except Refusal as exc:
        ep.refused, ep.message = exc.reason, str(exc)
        if plan is not None:
            ep.actions, ep.steps = plan.actions, len(plan.actions)
    ep.bot_success, ep.bot_steps = _bot(level, seed)
    return ep


def _play_from_views(agent: Any, env: Any, obs: dict, ep: Episode) -> None:
    """The episode as the observation policy plays it: each action from the observation alone."""
    policy = agent.policy()
    reward = 0.0
    try:
        policy.reset(obs)
        assert policy.plan is not None
        ep.shortest = _shortest(env, policy.plan.task.verb)
        while True:
            action = policy.act(obs)
            ep.actions.append(action)
            obs, reward, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                if truncated and not terminated:
                    ep.message = f"the level's step budget ({env.unwrapped.max_steps}) ran out"
                break
    except Refusal as exc:
        ep.refused, ep.message = exc.reason, str(exc)
    ep.success, ep.steps = reward > 0 and ep.refused is None, len(ep.actions)
    if policy.plan is not None:
        ep.decision_ms = policy.plan.decision_ms[: len(ep.actions)]


RESET_SECONDS = 10.0
"""How long minigrid's level generator may take over one seed: it places objects and the agent by drawing cells
until one is free, and for a few seeds of crowded levels (SynthS5R2) it never finds one."""


class _OutOfTime(Exception):
    pass


@contextlib.contextmanager
def _time_limit(seconds: float, what: str) -> Iterator[None]:
    """The block, ended by _OutOfTime(``what``) once ``seconds`` have passed (SIGALRM: a process's main thread; the
    handler before is put back after)."""

    def alarm(signum: int, frame: object) -> None:
        raise _OutOfTime(what)

    previous = signal.signal(signal.SIGALRM, alarm)
    try:
        signal.setitimer(signal.ITIMER_REAL, seconds)
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _reset(env: Any, seed: int) -> dict:
    """The first observation of ``seed`` (minigrid's printing silenced); _OutOfTime where the level's generator
    does not return within :data:`RESET_SECONDS`."""
    with _time_limit(RESET_SECONDS, f"minigrid's generator did not build this seed within {RESET_SECONDS:g} s"):
        with _quiet():
            obs, _ = env.reset(seed=seed)
    return obs


BOT_SECONDS = 3.0
"""How long the bot may take over one decision: its ``replan`` can loop for ever (UnlockToUnlock); an episode where
it does not decide in time, or where it raises (the PutNext*Carrying levels), counts as one it failed."""


def _bot(level: str, seed: int) -> tuple[bool, int]:
    env = make(level)
    _reset(env, seed)
    steps, reward = 0, 0.0
    try:
        bot = BabyAIBot(env.unwrapped)
        while True:
            with _time_limit(BOT_SECONDS, f"the bot did not decide in {BOT_SECONDS:g} s"):
                action = bot.replan()
            _, reward, terminated, truncated, _ = env.step(action)
            steps += 1
            if terminated or truncated:
                return reward > 0, steps
    except Exception:  # noqa: BLE001 (the bot's own failures, whatever they are, count as its failed episodes)
        return False, steps


def summary(episodes: list[Episode]) -> dict:
    """Success, steps on successes against the shortest path and against the bot (on the episodes both solved),
    refusals by reason and ms per decision; over the episodes the level's generator built."""
    built = [e for e in episodes if e.generated]
    n = len(built)
    won = [e for e in built if e.success]
    both = [e for e in won if e.bot_success]
    timed = [t for e in built for t in e.decision_ms]
    shortest = [e for e in won if e.shortest is not None]
    return {
        "level": episodes[0].level if episodes else None,
        "observe": episodes[0].observe if episodes else None,
        "episodes": n,
        "not_generated": len(episodes) - n,
        "success": len(won) / n if n else 0.0,
        "bot_success": sum(e.bot_success for e in built) / n if n else 0.0,
        "mean_steps": mean(e.steps for e in won) if won else None,
        "bot_mean_steps_same_episodes": mean(e.bot_steps for e in both) if both else None,
        "mean_steps_same_episodes": mean(e.steps for e in both) if both else None,
        "steps_over_shortest": (sum(e.steps for e in shortest) / sum(e.shortest or 0 for e in shortest) - 1)
        if shortest
        else None,
        "refused": dict(Counter(e.refused for e in built if e.refused is not None)),
        "failed_after_acting": sum(1 for e in built if e.refused is None and not e.success),
        "ms_per_decision": mean(timed) if timed else None,
    }


EPISODES_PER_TASK = 10
"""Episodes a worker process plays per task it is handed (``jobs`` > 1): few enough to spread a level over every
worker, enough that handing them out costs little."""


def run(
    agent: Any,
    levels: list[str],
    episodes: int,
    seed: int,
    on_episode: Callable[[str, Episode], None] | None = None,
    observe: str = "grid",
    jobs: int = 1,
    make_agent: Callable[[], Any] | None = None,
) -> dict[str, list[Episode]]:
    """``episodes`` episodes of each level, from seeds ``seed``, ``seed + 1``, ...: the same seeds for every level
    and for the bot; ``observe``: what the agent reads (see :data:`OBSERVE`). With ``jobs`` > 1 the episodes are
    played by that many worker processes, each with its own agent from ``make_agent``; every episode depends on its
    level and seed alone, so the results are the same as with one process (but for the times of decisions)."""
    names = [check_level(level, observe) for level in levels]
    played = [(name, seed + i) for name in names for i in range(episodes)]
    if jobs <= 1 or make_agent is None or len(played) <= EPISODES_PER_TASK:
        agent = agent if agent is not None or make_agent is None else make_agent()
        found = {}
        for name, s in played:
            ep = found[name, s] = play(agent, name, s, observe)
            if on_episode is not None:
                on_episode(name, ep)
    else:
        found = _in_processes(played, observe, jobs, make_agent, on_episode)
    return {name: [found[name, seed + i] for i in range(episodes)] for name in names}


def _in_processes(
    played: list[tuple[str, int]],
    observe: str,
    jobs: int,
    make_agent: Callable[[], Any],
    on_episode: Callable[[str, Episode], None] | None,
) -> dict[tuple[str, int], Episode]:
    """The episodes ``played`` (level, seed), spread over ``jobs`` fresh processes (spawned: nothing of this one's
    state, threads or caches goes with them)."""
    tasks = [played[k : k + EPISODES_PER_TASK] for k in range(0, len(played), EPISODES_PER_TASK)]
    found: dict[tuple[str, int], Episode] = {}
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(jobs, mp_context=context, initializer=_start_worker, initargs=(make_agent,)) as pool:
        pending = [pool.submit(_play_many, task, observe) for task in tasks]
        try:
            for done in as_completed(pending):
                for ep in done.result():
                    found[ep.level, ep.seed] = ep
                    if on_episode is not None:
                        on_episode(ep.level, ep)
        except BaseException:
            for future in pending:
                future.cancel()
            raise
    return found


_worker_agent: Any = None


def _start_worker(make_agent: Callable[[], Any]) -> None:
    global _worker_agent
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle: it stops the pool
    parent = os.getppid()
    threading.Thread(target=_end_with, args=(parent,), daemon=True).start()
    _worker_agent = make_agent()


def _end_with(parent: int) -> None:
    """A worker ends when the process that started it is gone (killed, say), instead of playing on alone."""
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(1)


def _play_many(task: list[tuple[str, int]], observe: str) -> list[Episode]:
    return [play(_worker_agent, level, seed, observe) for level, seed in task]


def as_json(results: dict[str, list[Episode]]) -> dict:
    """A summary per level and every episode (seed, mission, actions, outcome), so that anyone can replay it."""
    return {
        "levels": [summary(eps) for eps in results.values()],
        "episodes": [
            {k: v for k, v in asdict(e).items() if k != "decision_ms"} for eps in results.values() for e in eps
        ],
    }
