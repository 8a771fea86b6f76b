"""Every setting of the translator (model size, corpus, training) and their ranges, without torch: the options of
``train translator`` and the checks of a translator's manifest read them from here."""

from __future__ import annotations

from dataclasses import dataclass

from robotask.core.ranges import Range
from robotask.core.spec import MAX_SEED


@dataclass
class TranslatorConfig:
    """Every knob of the translator: model size, corpus and training."""

    world: str = "two"
    """'two' or 'three'."""
    seed: int = 0
    """Seed of the corpus, initialisation and batching."""
    d_model: int = 64
    """T5 hidden size."""
    d_ff: int = 128
    """T5 feed-forward size."""
    num_layers: int = 2
    """Encoder layers."""
    num_decoder_layers: int = 2
    """Decoder layers."""
    num_heads: int = 4
    """Attention heads."""
    n_train: int = 40_000
    """Training examples generated."""
    n_held_out: int = 4_000
    """Held-out examples (from held-out templates)."""
    n_grammar: int = 20_000
    """Training examples of the grammar's families (negation, disjunction, conditions, hedges), on top."""
    n_grammar_held_out: int = 1_400
    """Held-out examples of the grammar's families (from their held-out templates)."""
    batch_size: int = 64
    """Examples per supervised step."""
    steps: int = 6_000
    """Supervised steps."""
    lr: float = 2e-3
    """Adam learning rate (linear warm-up, then cosine decay)."""
    rl_steps: int = 150
    """RL fine-tuning steps (+1 correct, -1 incorrect, temperature sampling)."""
    rl_batch_size: int = 64
    """Examples per RL step."""
    rl_lr: float = 1e-4
    """RL learning rate."""
    temperature: float = 1.0
    """Sampling temperature of RL fine-tuning."""
    reject_quantile: float = 0.002
    """Confidence threshold: this quantile of held-out confidences of correct translations."""


TRANSLATOR_RANGES = {
    "seed": Range(0, MAX_SEED),
    "steps": Range(1, 10_000_000),
    "rl_steps": Range(0, 10_000_000),
    "n_train": Range(1, 100_000_000),
    "n_grammar": Range(0, 100_000_000),
    "n_held_out": Range(1, 100_000_000),
    "n_grammar_held_out": Range(0, 100_000_000),
    "batch_size": Range(1, 65_536),
    "rl_batch_size": Range(1, 65_536),
    "d_model": Range(1),
    "d_ff": Range(1),
    "num_layers": Range(1),
    "num_decoder_layers": Range(1),
    "num_heads": Range(1),
    "lr": Range(0),
    "rl_lr": Range(0),
    "temperature": Range(0, open_lo=True),
    "reject_quantile": Range(0, 1),
}
"""What a translator setting may be: as a ``train translator`` option and in a manifest's ``config``."""
