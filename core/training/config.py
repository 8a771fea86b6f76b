"""Every setting of value-function training: the extended rewards and the training run."""

from __future__ import annotations

from dataclasses import dataclass, field

from robotask.core.ranges import Range
from robotask.core.spec import MAX_ROOM, MAX_SEED, MIN_ROOM, WorldSpec
from robotask.core.values.nets import NetworkConfig


@dataclass
class RewardConfig:
    """The extended rewards."""

    r_max: float = 2.0
    """Terminal reward for picking up goal g when g belongs to the task."""
    r_min: float = -0.1
    """Terminal reward for picking up goal g when g does not belong to the task."""
    r_min_bar: float = -2.0
    """Extended penalty for ending at any object other than goal g."""
    step: float = -0.1
    """Reward of every other step."""
    gamma: float = 0.97
    """Discount factor."""


@dataclass
class TrainConfig:
    """Every knob of value-function training (the manifest of each shipped model records the values it used)."""

    world: str = "two"
    """'two' or 'three'."""
    room: int = 5
    """The room it trains in, cells inside the walls (the network serves any room afterwards)."""
    distractors: int = -1
    """Distractors beside the goal (-1: the room's default, 4 in the 5x5 room)."""
    budget: int = -1
    """Steps of an episode (-1: the room's default, 20 in the 5x5 room)."""
    seed: int = 0
    """Seed of scenes, exploration, network initialisation and replay sampling."""
    env_steps: int = 1_000_000
    """Environment steps in total (all base tasks together)."""
    n_envs: int = 16
    """Parallel environments; one network update per step of all of them."""
    warmup_steps: int = 1000
    """Random-action steps that fill the replay buffer and goal buffer before learning starts."""
    buffer_size: int = 300_000
    """Replay buffer capacity (transitions)."""
    batch_size: int = 64
    """Replayed states per update; each trains all base tasks for goals_per_state goals and every action of the
    state, not only the one taken (the world is stepped once per action from the stored layout and pose, one-step
    targets): the behaviour policy takes the greedy action most of the time, so otherwise the values of the other
    actions are learned only through generalisation, their gaps shrink, and a greedy agent far from its goal
    turns in circles."""
    goals_per_state: int = 8
    """Goals trained per transition: the objects in its layout, then (with twin_goals) absent goals much like
    them, filled up with other goals of the goal buffer."""
    twin_goals: bool = True
    """Fill the goals of a transition with absent goals that differ from a present object in one attribute: without
    them a metal ball in view lends its value to the absent plastic one, and satisfiable goals name objects that
    are not there."""
    pickup_fraction: float = 0.4
    """Share of each batch drawn from pickup (terminal) transitions."""
    noop_fraction: float = 0.1
    """Share of each batch drawn from transitions that left the agent where it was (a pickup facing no object, a
    step into a wall): actions the near-greedy behaviour rarely takes; a greedy agent that values one of them too
    highly stands still until its steps run out."""
    revisit_fraction: float = 0.0
    """Share of each batch drawn from transitions out of a pose the episode had been at before: the states where
    the acting policy turns in circles, whose values are inconsistent (a greedy loop is impossible under exact
    values) and which uniform replay seldom draws."""
    greedy_envs: int = 0
    """Parallel environments that act greedily (no exploration) once exploration has annealed, so that the
    replay holds the states where the greedy policy loops."""
    lr: float = 2e-3
    """Adam learning rate at the start; cosine-annealed to lr_final."""
    lr_final: float = 1e-5
    """Learning rate at the end."""
    tau: float = 0.01
    """Polyak rate of the target network."""
    eps_start: float = 1.0
    """Exploration rate at the start."""
    eps_end: float = 0.1
    """Exploration rate after annealing."""
    eps_fraction: float = 0.1
    """Fraction of env_steps over which the exploration rate anneals."""
    eval_every: int = 2000
    """Updates between greedy evaluations."""
    eval_episodes: int = 200
    """Episodes per base task in each periodic evaluation."""
    final_eval_episodes: int = 1000
    """Episodes per base task in the final evaluation recorded in the manifest."""
    stop_success: float = 0.995
    """Stop early once every base task reaches this greedy success in a periodic evaluation."""
    threads: int = 0
    """torch threads (0: torch's default)."""
    model_loss: float = 1.0
    """Weight of the loss on what transitions show about the network's map."""
    other_tasks: int | None = 1
    """Train each goal's member tasks and this many others per replayed state (None: every task); each (task,
    goal) pair is a recurrence of its own, so fewer are cheaper."""
    init_from: str | None = None
    """Start from the weights of this artifact folder (continued training; its network config must match)."""
    rewards: RewardConfig = field(default_factory=RewardConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)

    @property
    def spec(self) -> WorldSpec:
        """The world it trains in."""
        return WorldSpec(self.world, self.room, self.distractors, self.budget)


LIMITS: dict[str, Range] = {
    "room": Range(MIN_ROOM, MAX_ROOM),
    "distractors": Range(-1, 10_000),
    "budget": Range(-1, 100_000),
    "seed": Range(0, MAX_SEED),
    "env_steps": Range(1, 100_000_000),
    "n_envs": Range(1, 4096),
    "warmup_steps": Range(0, 100_000_000),
    "buffer_size": Range(1, 10_000_000),
    "batch_size": Range(1, 65_536),
    "goals_per_state": Range(1, 4096),
    "pickup_fraction": Range(0, 1),
    "noop_fraction": Range(0, 1),
    "revisit_fraction": Range(0, 1),
    "greedy_envs": Range(0, 4096),
    "lr": Range(0),
    "lr_final": Range(0),
    "tau": Range(0, 1),
    "eps_start": Range(0, 1),
    "eps_end": Range(0, 1),
    "eps_fraction": Range(0, 1),
    "eval_every": Range(1, 100_000_000),
    "eval_episodes": Range(1, 1_000_000),
    "final_eval_episodes": Range(1, 1_000_000),
    "stop_success": Range(0),
    "threads": Range(0, 256),
    "model_loss": Range(0),
    "other_tasks": Range(-1, 4096),
}
"""The range of each numeric setting (inclusive; None: unbounded), checked before a run starts. Every integer has
an upper bound that a run can meet: a larger number is refused with a message instead of hanging or overflowing."""

REPLAY_FRACTIONS = ("pickup_fraction", "noop_fraction", "revisit_fraction")
"""Shares of each batch drawn from the replay's special pools: together at most the whole batch."""
