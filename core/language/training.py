"""Training the translator: supervised on the generated corpus, then RL fine-tuning (+1 correct, -1 incorrect)."""

from __future__ import annotations

import math
import random
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import torch
import torch.nn.functional as F
from transformers import T5Config, T5ForConditionalGeneration

from robotask.core.artifacts import manifest_header, versions
from robotask.core.attributes import Vocabulary, vocabulary
from robotask.core.language.agreement import agreement_table, choose_threshold, differing_readings
from robotask.core.language.config import TRANSLATOR_RANGES, TranslatorConfig
from robotask.core.language.corpus import Example, build_corpus
from robotask.core.language.grammar_corpus import grammar_examples
from robotask.core.language.model import SCHEMA_VERSION, Translator, output_symbols
from robotask.core.language.symbols import EOS, MAX_OUTPUT, N_BYTE_IDS, PAD, target_symbols
from robotask.core.language.t5_arrays import lite_config
from robotask.core.ranges import check_ranges


def build_t5(config: TranslatorConfig, voc: Vocabulary) -> Any:
    """A new transformers T5 of ``config``, with byte inputs and the output symbols of ``voc``."""
    t5 = T5Config(
        vocab_size=N_BYTE_IDS + len(output_symbols(voc)),
        d_model=config.d_model,
        d_kv=config.d_model // config.num_heads,
        d_ff=config.d_ff,
        num_layers=config.num_layers,
        num_decoder_layers=config.num_decoder_layers,
        num_heads=config.num_heads,
        dropout_rate=0.0,
        feed_forward_proj="relu",
        pad_token_id=PAD,
        eos_token_id=EOS,
        decoder_start_token_id=PAD,
    )
    return T5ForConditionalGeneration(t5)


@dataclass
class TranslatorProgress:
    phase: str
    step: int
    total: int
    loss: float
    accuracy: float | None


def _apply(opt: torch.optim.Optimizer, model: Any, loss: torch.Tensor) -> None:
    """One optimiser step on ``loss`` with gradients clipped to norm 1."""
    opt.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
    opt.step()


def input_tensors(translator: Translator, texts: list[str]) -> tuple[torch.Tensor, torch.Tensor]:
    """The translator's input ids and attention mask of texts, as torch tensors."""
    input_ids, mask = translator._input_ids(texts)
    return torch.from_numpy(input_ids), torch.from_numpy(mask)


def constrained(translator: Translator, logits: torch.Tensor, rows: torch.Tensor | None = None) -> torch.Tensor:
    """:meth:`Translator.constrained_logits` on torch logits, gradients kept."""
    allowed = torch.from_numpy(translator.allowed)
    masked = torch.full_like(logits, -math.inf)
    masked[..., allowed] = logits[..., allowed]
    if rows is not None:
        masked = masked.masked_fill(~rows, -math.inf)
    return masked


def generate(
    translator: Translator,
    input_ids: torch.Tensor,
    mask: torch.Tensor,
    choose: Any,
    texts: list[str] | None = None,
    rules: str = "all",
) -> tuple[list[list[str]], list[torch.Tensor]]:
    """Constrained autoregressive decoding in torch, gradients kept (fine-tuning samples with it).
    ``choose(log_probs)`` returns (next ids, a per-row score of the choice); with ``texts`` (the rows' inputs) each
    row produces only the ids its :meth:`Translator.prefix` under ``rules`` allows. Returns the symbols of each row
    and the scores of each step (zero once a row has ended)."""
    model = translator.model
    encoder = model.get_encoder()(input_ids=input_ids, attention_mask=mask)
    n = len(input_ids)
    seq = torch.full((n, 1), PAD, dtype=torch.long)
    done = torch.zeros(n, dtype=torch.bool)
    scores = []
    prefixes = [translator.prefix(text, rules) for text in texts] if texts is not None else None
    for _ in range(MAX_OUTPUT):
        logits = model(encoder_outputs=encoder, attention_mask=mask, decoder_input_ids=seq).logits[:, -1]
        rows = None if prefixes is None else torch.from_numpy(translator.grammar_mask(prefixes, logits.shape[-1]))
        nxt, score = choose(torch.log_softmax(constrained(translator, logits, rows), dim=-1))
        scores.append(torch.where(done, torch.zeros_like(score), score))
        nxt = torch.where(done, torch.full_like(nxt, EOS), nxt)
        for prefix, i in zip(prefixes or [], nxt.tolist()):
            prefix.push(translator.id_kinds.get(i, "token"), i)
        seq = torch.cat([seq, nxt[:, None]], dim=1)
        done = done | (nxt == EOS)
        if done.all():
            break
    return translator.symbols_of(seq[:, 1:].tolist()), scores


def _batch(translator: Translator, examples: list[Example]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    input_ids, mask = input_tensors(translator, [e.text for e in examples])
    targets = [[translator.symbol_ids[s] for s in target_symbols(e.target)] + [EOS] for e in examples]
    width = max(len(t) for t in targets)
    labels = torch.full((len(targets), width), -100, dtype=torch.long)
    for r, row in enumerate(targets):
        labels[r, : len(row)] = torch.tensor(row)
    return input_ids, mask, labels


def _shift(labels: torch.Tensor) -> torch.Tensor:
    dec = torch.full_like(labels, PAD)
    dec[:, 1:] = labels[:, :-1].clamp(min=0)
    return dec


def exact_match(
    translator: Translator, examples: list[Example], batch: int = 256
) -> tuple[float, list[float], list[bool]]:
    """Exact-match accuracy of greedy decoding (no rejection); also each example's confidence and correctness."""
    confs, right = [], []
    for i in range(0, len(examples), batch):
        chunk = examples[i : i + batch]
        for e, (symbols, conf) in zip(chunk, translator.decode([e.text for e in chunk])):
            confs.append(conf)
            right.append(symbols == target_symbols(e.target))
    return sum(right) / max(1, len(right)), confs, right


def train_translator(
    config: TranslatorConfig,
    on_progress: Callable[[TranslatorProgress], None] | None = None,
) -> Translator:
    """Build the corpus, train supervised then with RL, calibrate the confidence threshold; returns the translator
    with its manifest (corpus seed, held-out accuracy, versions)."""
    check_ranges(config, TRANSLATOR_RANGES, "translator")
    start = time.perf_counter()
    torch.manual_seed(config.seed)
    rng = random.Random(config.seed)
    voc = vocabulary(config.world)
    train, held_out = build_corpus(voc, config.seed, config.n_train, config.n_held_out)
    grammar_held_out: list[Example] = []
    if config.n_grammar:  # the grammar's families, from seeds of their own so the template corpus stays as it was
        train = train + grammar_examples(voc, config.seed + 1_000_003, config.n_grammar)
        grammar_held_out = grammar_examples(voc, config.seed + 2_000_003, config.n_grammar_held_out, held_out=True)
    model = build_t5(config, voc)
    translator = Translator(model, voc, {"metrics": {}})
    model.train()
    _supervised(translator, train, config, rng, on_progress)
    _fine_tune(translator, train, config, rng, on_progress)
    model.eval()
    metrics = _measure(translator, train, held_out, grammar_held_out, config)
    translator.manifest = {
        **manifest_header("translator", SCHEMA_VERSION, config.world, config),
        "corpus_seed": config.seed,
        "symbols": list(translator.symbols),
        "t5": lite_config(model.config),
        "wall_time_s": round(time.perf_counter() - start, 1),
        "metrics": metrics,
        "versions": versions("transformers"),
    }
    if on_progress:
        on_progress(TranslatorProgress("done", config.steps, config.steps, 0.0, metrics["held_out_exact_match"]))
    return translator


def _supervised(
    translator: Translator,
    train: list[Example],
    config: TranslatorConfig,
    rng: random.Random,
    on_progress: Callable[[TranslatorProgress], None] | None,
) -> None:
    """Teacher-forced cross-entropy under the decoder's constraints, with warm-up and a cosine learning rate."""
    model = translator.model
    opt = torch.optim.Adam(model.parameters(), lr=config.lr)
    warmup = max(1, config.steps // 20)
    for step in range(config.steps):
        lr = config.lr * min(1.0, (step + 1) / warmup) * 0.5 * (1 + math.cos(math.pi * step / config.steps))
        for g in opt.param_groups:
            g["lr"] = lr
        batch = rng.sample(train, config.batch_size)
        input_ids, mask, labels = _batch(translator, batch)
        logits = model(input_ids=input_ids, attention_mask=mask, decoder_input_ids=_shift(labels)).logits
        logits = constrained(translator, logits)
        loss = F.cross_entropy(logits.view(-1, logits.shape[-1]), labels.view(-1), ignore_index=-100)
        _apply(opt, model, loss)
        if on_progress and step % 50 == 0:
            on_progress(TranslatorProgress("supervised", step, config.steps, float(loss.detach()), None))


def _fine_tune(
    translator: Translator,
    train: list[Example],
    config: TranslatorConfig,
    rng: random.Random,
    on_progress: Callable[[TranslatorProgress], None] | None,
) -> None:
    """RL fine-tuning: sample with temperature, +1 for an exactly correct expression, -1 otherwise (REINFORCE with
    a mean baseline)."""
    model = translator.model
    opt = torch.optim.Adam(model.parameters(), lr=config.rl_lr)
    for step in range(config.rl_steps):
        batch = rng.sample(train, config.rl_batch_size)
        input_ids, mask, _ = _batch(translator, batch)
        seq, logp = _sample(translator, input_ids, mask, config.temperature, [e.text for e in batch])
        rewards = torch.tensor([1.0 if s == target_symbols(e.target) else -1.0 for s, e in zip(seq, batch)])
        advantage = rewards - rewards.mean()
        loss = -(advantage * logp).mean()
        _apply(opt, model, loss)
        if on_progress and step % 25 == 0:
            on_progress(TranslatorProgress("rl", step, config.rl_steps, float(rewards.mean()), None))


def _measure(
    translator: Translator,
    train: list[Example],
    held_out: list[Example],
    grammar_held_out: list[Example],
    config: TranslatorConfig,
) -> dict:
    """Exact match on the training, held-out and grammar held-out examples (by family), the confidence threshold
    (a quantile of the held-out confidences of correct translations) and the calibrated agreement threshold; the
    translator takes both thresholds."""
    train_acc, _, _ = exact_match(translator, train[:2000])
    held_acc, confs, right = exact_match(translator, held_out)
    grammar_acc, _, grammar_right = exact_match(translator, grammar_held_out)
    correct_confs = sorted(c for c, r in zip(confs, right) if r)
    threshold = correct_confs[int(config.reject_quantile * len(correct_confs))] if correct_confs else 0.0
    by_family: dict[str, list[bool]] = {}
    for e, r in zip(held_out + grammar_held_out, right + grammar_right):
        by_family.setdefault(e.family, []).append(r)
    translator.threshold = threshold
    table = agreement_table(
        *differing_readings(translator, held_out + grammar_held_out), examples=len(held_out) + len(grammar_held_out)
    )
    agreement = choose_threshold(table)
    translator.agreement_threshold = agreement
    return {
        "train_exact_match": train_acc,
        "held_out_exact_match": held_acc,
        "held_out_by_family": {k: sum(v) / len(v) for k, v in sorted(by_family.items())},
        "held_out_examples": len(held_out),
        "grammar_held_out_exact_match": grammar_acc if grammar_held_out else None,
        "grammar_held_out_examples": len(grammar_held_out),
        "confidence_threshold": threshold,
        "agreement_threshold": agreement,
        "agreement_table": [asdict(row) for row in table],
    }


def _sample(
    translator: Translator, input_ids: torch.Tensor, mask: torch.Tensor, temperature: float, texts: list[str]
) -> Any:
    """Temperature sampling of output symbols under the grounding rules of the decoder for ``texts``; returns the
    symbol lists and their summed log-probabilities. Sampling leaves out the rules inference adds (every attribute
    word used, NOT and OR only where asked for, brackets only around AND or OR), so that fine-tuning still
    penalises those mistakes and the model learns to avoid them itself rather than leaning on the decoder."""

    def sample(logp: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        dist = torch.distributions.Categorical(logits=logp / temperature)
        nxt = dist.sample()
        return nxt, dist.log_prob(nxt)

    symbols, scores = generate(translator, input_ids, mask, sample, texts, rules="grounding")
    return symbols, torch.stack(scores).sum(dim=0)
