"""The translator: a small T5 trained here, bytes in (ByT5's ids), expression symbols out, constrained decoding."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, cast

import numpy as np
from safetensors import SafetensorError
from safetensors.numpy import save_file as save_arrays

from robotask.core.artifacts import check_fields, check_header, read_manifest, read_weights, write_artifact
from robotask.core.attributes import Vocabulary, vocabulary
from robotask.core.backends import Backend, torch_backend
from robotask.core.errors import ArtifactError, InvalidText, check_text
from robotask.core.expr import Expr, ExprError, Or, Token, canonical, factored, parse, validate
from robotask.core.kinds import ErrorKind
from robotask.core.language.agreement import (
    attribute_exception,
    impossible_against,
    plain_construction,
    reading_likelihood,
    reading_symbols,
    support,
)
from robotask.core.language.config import TRANSLATOR_RANGES, TranslatorConfig  # noqa: F401 (re-exported)
from robotask.core.language.grammar import Prefix
from robotask.core.language.lexicon import WordChecker
from robotask.core.language.normalise import without_courtesies
from robotask.core.language.reader import Reader
from robotask.core.language.reading import Reading
from robotask.core.language.symbols import (  # noqa: F401 (re-exported)
    ANY_SYMBOL,
    BYTE_OFFSET,
    EOS,
    MAX_INPUT_BYTES,
    MAX_OUTPUT,
    N_BYTE_IDS,
    OPERATOR_SYMBOLS,
    PAD,
    UNK,
    target_symbols,
)
from robotask.core.language.t5_arrays import T5Arrays, log_softmax, shape_mismatch
from robotask.core.language.task import Place, Task, Verb, anchorless, read_task
from robotask.core.language.vocabulary import EXAMPLE_ANSWER
from robotask.core.ranges import Range, range_checks
from robotask.core.resolve import truth_table

SCHEMA_VERSION = 1
NEVER = 1.01  # an agreement threshold no likelihood reaches
PROBABILITY_TIE = 1e-5
"""A confidence or support this close below its calibrated threshold counts as reaching it: the thresholds are
probabilities the T5 gave held-out examples, and float rounding (which differs between numpy and torch, and with
the batch a text is decoded in) moves a probability by about 1e-6, so it must not decide whether a text at the
threshold is acted on."""


def output_symbols(voc: Vocabulary) -> tuple[str, ...]:
    return (*OPERATOR_SYMBOLS, ANY_SYMBOL, *voc.tokens)


def encode_text(text: str) -> list[int]:
    """ByT5 ids of ``text`` (lower-cased, trimmed), ending with EOS."""
    data = text.strip().lower().encode("utf-8")[:MAX_INPUT_BYTES]
    return [b + BYTE_OFFSET for b in data] + [EOS]


def default_lite_config(config: TranslatorConfig) -> dict:
    """The T5 settings of :func:`build_t5` (transformers' T5Config defaults for what it does not set)."""
    return {
        "d_model": config.d_model,
        "d_kv": config.d_model // config.num_heads,
        "num_heads": config.num_heads,
        "num_layers": config.num_layers,
        "num_decoder_layers": config.num_decoder_layers,
        "relative_attention_num_buckets": 32,
        "relative_attention_max_distance": 128,
        "layer_norm_epsilon": 1e-6,
        "scale_decoder_outputs": True,
    }


@dataclass
class Translation:
    """The outcome of translating one text."""

    text: str
    expression: Expr | None
    symbols: list[str]
    confidence: float
    no_preference: bool = False
    error: str | None = None
    unknown_words: list[str] = field(default_factory=list)
    """The words it does not know: those a rejection names, or those a reading left out (read back, naming them)."""
    error_kind: ErrorKind | None = None
    """Why it was rejected (or, ``unsure`` with ``confirm``, held back for a read-back)."""
    confirm: bool = False
    """The reading should be read back and confirmed before acting on it: the T5 and the rule-based reader
    disagree (or the T5 has no reading) and the T5 stands against the reader's reading (``support`` below the
    agreement threshold), or the reader guessed a clipped word or left unknown words out."""
    task: Task | None = None
    """The verb and place of the request where it is not a plain pickup (:func:`read_task`); the expression is
    then its object's, and ``anchor`` the anchor's of a put-next-to."""
    anchor: Expr | None = None
    anchor_place: Place | None = None
    """The place of the anchor ("next to the key on your left")."""
    without_anchor: Translation | None = None
    """A put next to whose anchor names nothing ("put it next to it"), refused as such: the rest of it, read, so
    that a conversation can ask next to which object."""
    support: float | None = None
    """Where the two readings differ: the evidence for acting on the reader's reading (:mod:`agreement`)."""

    @property
    def ok(self) -> bool:
        return self.error is None

    @property
    def plain_pickup(self) -> bool:
        """A pickup with no place: what the interaction loop of the thesis carries out."""
        return self.task is None

    def as_json(self) -> dict:
        out = {
            "text": self.text,
            "expression": None if self.expression is None else str(self.expression),
            "tokens": [s for s in self.symbols if s not in OPERATOR_SYMBOLS and s != ANY_SYMBOL],
            "confidence": round(self.confidence, 4),
        }
        if self.no_preference:
            out["no_preference"] = True
        if self.error:
            out["error"] = self.error
            out["error_kind"] = self.error_kind
        if self.confirm:
            out["confirm"] = True
        if self.ok and self.unknown_words:
            out["left_out"] = list(self.unknown_words)
        if self.support is not None:
            out["support"] = round(self.support, 4)
        if self.task is not None:
            out["verb"] = self.task.verb.value
            if self.task.place is not None:
                out["place"] = self.task.place.value
            if self.anchor is not None:
                out["anchor"] = str(self.anchor)
            if self.anchor_place is not None:
                out["anchor_place"] = self.anchor_place.value
            if self.task.held:
                out["object"] = "what I carry"
        return out


class ModelError(ArtifactError):
    """A translator artifact that is missing, corrupt or made for another world."""


WEIGHTS = "model.safetensors"
T5_RANGES = {
    "d_kv": Range(1),
    "d_model": Range(1),
    "num_heads": Range(1),
    "num_layers": Range(1),
    "num_decoder_layers": Range(1),
    "layer_norm_epsilon": Range(0, 1, open_lo=True, open_hi=True),
    "relative_attention_num_buckets": Range(1),
    "relative_attention_max_distance": Range(1),
}
"""What a manifest's T5 shape may hold."""


def check_translator_manifest(manifest: dict, path: Path, world: str | None) -> str:
    """Validate a translator manifest (kind, schema, world, config, the T5 shape, the threshold); returns its world."""
    found = check_header(manifest, path, "translator", SCHEMA_VERSION, world)
    check_fields(
        manifest.get("config"),
        TranslatorConfig,
        f"{path}: field 'config'",
        range_checks(TRANSLATOR_RANGES),
        allow_missing=True,
    )
    t5 = manifest.get("t5")
    if t5 is not None and (
        not isinstance(t5, dict) or any(k not in T5_RANGES and k != "scale_decoder_outputs" for k in t5)
    ):
        raise ArtifactError(f"{path}: field 't5' is not a T5 shape")
    for key, ok in T5_RANGES.items():
        if t5 is not None and key in t5 and not (type(t5[key]) in (int, float) and t5[key] in ok):
            raise ArtifactError(f"{path}: field 't5.{key}' is out of range ({t5[key]!r})")
    metrics = manifest.get("metrics")
    threshold = metrics.get("confidence_threshold") if isinstance(metrics, dict) else None
    if not isinstance(threshold, int | float) or isinstance(threshold, bool) or not 0 <= threshold <= 1:
        raise ArtifactError(
            f"{path}: field 'metrics.confidence_threshold' must be a number in [0, 1], not {threshold!r}"
        )
    assert isinstance(metrics, dict)  # a threshold was read from it
    agreement = metrics.get("agreement_threshold")
    if agreement is not None and (type(agreement) not in (int, float) or not 0 <= agreement <= NEVER):
        raise ArtifactError(
            f"{path}: field 'metrics.agreement_threshold' must be a number in [0, {NEVER}], not {agreement!r}"
        )
    if manifest.get("symbols") is not None and list(manifest["symbols"]) != list(output_symbols(vocabulary(found))):
        raise ArtifactError(f"{path}: field 'symbols' does not match the {found}-attribute world")
    return found


def _t5_lite() -> ModuleType:
    """The torch T5 (``--backend torch`` and training): imported only there, so that the numpy path never imports
    torch."""
    from robotask.core.language import t5_lite

    return t5_lite


class Translator:
    """A trained translator of one world: greedy constrained decoding plus rejection of unknown words."""

    def __init__(
        self, model: Any, voc: Vocabulary, manifest: dict, symbols_to_ids: dict[str, int] | None = None
    ) -> None:
        """``model``: a :class:`T5Arrays` (numpy), a :class:`~.t5_lite.T5Lite` (torch) or a transformers
        T5ForConditionalGeneration (training, user checkpoints)."""
        if hasattr(model, "eval"):
            model.eval()
        self.model, self.voc, self.manifest = model, voc, manifest
        self.runner: Any = model if isinstance(model, T5Arrays) else _t5_lite().TorchT5(model)
        """The model's encoder and decoder, numpy arrays in and out."""
        self.symbols = output_symbols(voc)
        self.symbol_ids = symbols_to_ids or {s: N_BYTE_IDS + i for i, s in enumerate(self.symbols)}
        self.id_symbols = {i: s for s, i in self.symbol_ids.items()}
        self.allowed = np.array([EOS, *self.symbol_ids.values()])
        self.kind_ids = {
            "EOS": EOS,
            **{s: self.symbol_ids[s] for s in (*OPERATOR_SYMBOLS, ANY_SYMBOL) if s in self.symbol_ids},
        }
        self.id_kinds = {i: k for k, i in self.kind_ids.items()}
        self.threshold = float(manifest.get("metrics", {}).get("confidence_threshold", 0.0))
        agreement = manifest.get("metrics", {}).get("agreement_threshold")
        self.agreement_threshold = NEVER if agreement is None else float(agreement)
        """From this support of the reader's reading on, a differing reading is acted on without a read-back
        (:mod:`robotask.core.language.agreement`); translators trained before it always read back."""

        self.words = WordChecker(voc)

        self.reader = Reader(voc, self.words.known, self.words.foreign)
        self.tokenizer: Any = None  # set for a user's own pretrained checkpoint

    # --- decoding --------------------------------------------------------------------------------------------

    def _input_ids(self, texts: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """The ids (rows, width) of texts, padded, and their attention mask."""
        if self.tokenizer is not None:
            enc = self.tokenizer([t.strip().lower() for t in texts], return_tensors="np", padding=True)
            return enc["input_ids"].astype(np.int64), enc["attention_mask"].astype(np.int64)
        ids = [encode_text(t) for t in texts]
        width = max(len(i) for i in ids)
        input_ids = np.full((len(ids), width), PAD, dtype=np.int64)
        for r, row in enumerate(ids):
            input_ids[r, : len(row)] = row
        return input_ids, (input_ids != PAD).astype(np.int64)

    def constrained_logits(self, logits: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """Logits with every id outside EOS and the world's symbols set to -inf; with ``rows`` (rows, ids)
        Boolean, also every id a row may not produce (see :meth:`grammar_mask`)."""
        masked = np.full_like(logits, -math.inf)
        masked[..., self.allowed] = logits[..., self.allowed]
        if rows is not None:
            masked[~rows] = -math.inf
        return masked

    def grammar_mask(self, prefixes: list[Prefix], width: int) -> np.ndarray:
        """(rows, width) Boolean: the ids each row may produce next under its :class:`Prefix`."""
        mask = np.zeros((len(prefixes), width), dtype=bool)
        for r, prefix in enumerate(prefixes):
            kinds = prefix.kinds()
            ids = [self.kind_ids[k] for k in kinds if k in self.kind_ids]
            if "token" in kinds:
                ids.extend(prefix.tokens())
            mask[r, ids or [EOS]] = True
        return mask

    def prefix(self, text: str, rules: str = "all") -> Prefix:
        """The decoding constraints of one input. ``rules`` 'grounding': base-task tokens only where the text names
        their attribute value (a typo of it included), so a translation never adds an attribute nobody asked for,
        and once each; symbols only where the expression can still be completed. 'all' adds: every attribute word
        accounted for, so none is dropped; NOT and OR only where a word of the text asks for them; brackets only
        around AND or OR."""

        def ids(tokens: Any) -> list[int]:
            return [self.symbol_ids[t] for t in sorted(tokens) if t in self.symbol_ids]

        named, named_groups = self.words.named(text)
        tokens = ids(named)
        if rules == "grounding":
            return Prefix(MAX_OUTPUT, tokens, brackets=False)
        groups = [ids(g) for g in named_groups]
        return Prefix(MAX_OUTPUT, tokens, [g for g in groups if g], self.words.operators(text))

    def symbols_of(self, ids: list[list[int]]) -> list[list[str]]:
        """The output symbols of each row of decoded ids, up to its end."""
        out = []
        for row in ids:
            symbols = []
            for i in row:
                if i == EOS:
                    break
                symbols.append(self.id_symbols[i])
            out.append(symbols)
        return out

    def decode(self, texts: list[str]) -> list[tuple[list[str], float]]:
        """Greedy constrained decoding, each row producing only what its :meth:`prefix` allows: the output symbols
        and a confidence (the lowest chosen-symbol probability)."""
        input_ids, mask = self._input_ids(texts)
        encoded = self.runner.encode(input_ids, mask)
        n = len(input_ids)
        seq = np.full((n, 1), PAD, dtype=np.int64)
        done = np.zeros(n, dtype=bool)
        prefixes = [self.prefix(text) for text in texts]
        scores = []
        for _ in range(MAX_OUTPUT):
            logits = self.runner.logits(encoded, mask, seq)[:, -1]
            logp = log_softmax(self.constrained_logits(logits, self.grammar_mask(prefixes, logits.shape[-1])))
            nxt = logp.argmax(axis=-1)  # ties: the lower id
            scores.append(np.where(done, np.float32(0), logp[np.arange(n), nxt]))
            nxt = np.where(done, EOS, nxt)
            for prefix, i in zip(prefixes, nxt.tolist()):
                prefix.push(self.id_kinds.get(i, "token"), i)
            seq = np.concatenate([seq, nxt[:, None]], axis=1)
            done |= nxt == EOS
            if done.all():
                break
        conf = np.exp(np.stack(scores).min(axis=0))  # ended rows score 0 = probability 1
        return [(s, float(c)) for s, c in zip(self.symbols_of(seq[:, 1:].tolist()), conf)]

    # --- translation -----------------------------------------------------------------------------------------

    def translate(self, text: str) -> Translation:
        return self.translate_many([text])[0]

    def translate_many(self, texts: list[str]) -> list[Translation]:
        """Translate texts in one batch; rejections carry a message naming what was not understood."""
        results: list[Translation | None] = [None] * len(texts)
        readings: dict[int, Reading] = {}
        todo = []
        for i, text in enumerate(texts):
            try:
                check_text(text, "the instruction")
            except InvalidText as exc:
                shown = text.encode("utf-8", "backslashreplace").decode("ascii", "backslashreplace")
                results[i] = Translation(shown, None, [], 0.0, error=str(exc), error_kind=ErrorKind.INVALID_TEXT)
                continue
            if not text.strip():
                results[i] = Translation(
                    text, None, [], 0.0, error="the instruction is empty", error_kind=ErrorKind.EMPTY
                )
                continue
            task = read_task(text)
            if anchorless(text):
                refusal = Translation(
                    text,
                    None,
                    [],
                    0.0,
                    error='Next to which object? Name it, e.g. "the key next to the red box"',
                    error_kind=ErrorKind.UNSUPPORTED_RELATION,
                )
                if task.verb is Verb.PUT_NEXT_TO and task.anchor_missing and task.refused is None:
                    rest = self._task_translation(text, task)  # the loop asks next to which object
                    refusal.without_anchor = rest if rest.ok else None
                results[i] = refusal
                continue
            if task.refused is not None:
                results[i] = Translation(
                    text,
                    None,
                    [],
                    0.0,
                    error=f"I can't {task.refused} things: I can pick them "
                    "up, go to them, put them next to another object and drop them",
                    unknown_words=[],
                    error_kind=ErrorKind.UNSUPPORTED_VERB,
                )
                continue
            if task.verb is not Verb.PICK_UP or task.place is not None:
                results[i] = self._task_translation(text, task)
                continue
            reading = self.reader.read(text)  # also what is not an instruction at all (digits, punctuation)
            if reading.error_kind is not None:
                results[i] = self._refusal(text, reading)
                continue
            readings[i] = reading
            todo.append(i)
        if todo:
            seen = [without_courtesies(t) for t in texts]  # what the T5 reads: "no" in "no rush" negates nothing
            models = {
                i: self._finish(texts[i], symbols, conf)
                for i, (symbols, conf) in zip(todo, self.decode([seen[i] for i in todo]))
            }
            differing = [i for i in todo if not (models[i].ok and self.same_meaning(models[i], readings[i]))]
            support = self._support(seen, differing, readings, models)
            apart = set(differing)
            for i in todo:  # where both mean the same objects, the T5's own translation is acted on
                tr = self._readers(models[i], readings[i], support.get(i)) if i in apart else models[i]
                if readings[i].guessed:  # a clipped word read as an attribute word: asked about, never acted on
                    tr.confirm = True
                if readings[i].skipped:  # unknown words left out of the reading: read back, naming them
                    tr.confirm = True
                    tr.unknown_words = list(readings[i].skipped)
                results[i] = tr
        return results  # type: ignore[return-value]

    def _support(
        self, texts: list[str], rows: list[int], readings: dict[int, Reading], models: dict[int, Translation]
    ) -> dict[int, float]:
        """The support of the reader's reading of each of ``rows`` (:func:`agreement.support`: the T5's likelihood
        of it or the T5's doubt about its own); none where no agreement threshold was calibrated. Every reading
        that gets here has an expression or says no preference (the others were refused before the T5 ran)."""
        if not rows or self.agreement_threshold > 1:
            return {}
        symbols = [reading_symbols(readings[i].expression, readings[i].no_preference, self.voc) for i in rows]
        found = reading_likelihood(self, [texts[i] for i in rows], symbols)
        return {
            i: support(
                p,
                models[i].confidence,
                impossible_against(
                    models[i].expression, readings[i].expression, "OR" in self.words.operators(texts[i]), self.voc
                )
                or attribute_exception(readings[i].expression)
                or plain_construction(
                    readings[i].expression, texts[i], self.reader.written_exactly(texts[i]), self.voc
                ),
            )
            for i, p in zip(rows, found)
        }

    def _task_translation(self, text: str, task: Task) -> Translation:
        """A request with a verb other than pick up, or a place: its object's words (and its anchor's) translated
        as any request is, the task kept beside them."""
        if task.verb is Verb.DROP:
            return Translation(text, None, [], 1.0, task=task)
        obj = Translation(text, None, [], 1.0) if task.held else self.translate(task.object_text)
        if not obj.ok:
            return obj
        if obj.task is not None:  # a second verb or place inside the object's words: never one of them dropped
            said = obj.task.place.value if obj.task.place is not None else obj.task.verb.value
            return Translation(
                text,
                None,
                [],
                0.0,
                error_kind=ErrorKind.UNSUPPORTED_RELATION,
                error=f"I can carry out one verb and one place at a time ({said!r} as well): say one, "
                'e.g. "the ball on your left"',
            )
        anchor = None
        if task.anchor_text is not None and not task.anchor_missing:
            anchor = self.translate(task.anchor_text)
            if not anchor.ok:
                return anchor
        obj.text, obj.task = text, task
        if anchor is not None:
            if anchor.task is not None and (anchor.task.verb is not Verb.PICK_UP or anchor.task.place is Place.NEXT_TO):
                said = anchor.task.place.value if anchor.task.place is not None else anchor.task.verb.value
                return Translation(
                    text,
                    None,
                    [],
                    0.0,
                    error_kind=ErrorKind.UNSUPPORTED_RELATION,
                    error=f"I can place the anchor one way at a time ({said!r} as well): say one, e.g. "
                    '"next to the key on your left"',
                )
            obj.anchor = anchor.expression
            if anchor.no_preference:
                obj.anchor = Or(tuple(Token(t) for t, c in self.voc.token_class.items() if c == "type"))
            obj.anchor_place = anchor.task.place if anchor.task is not None else None
            obj.confirm = obj.confirm or anchor.confirm
            obj.confidence = min(obj.confidence, anchor.confidence)
        return obj

    def _refusal(self, text: str, reading: Reading) -> Translation:
        """A rejection naming what the robot cannot do, or the words it does not know."""
        kind, words = reading.error_kind, reading.words
        if kind == ErrorKind.UNKNOWN_WORD:
            return Translation(
                text, None, [], 0.0, error=self.words.message(words), unknown_words=words, error_kind=kind
            )
        said = ", ".join(f"'{w}'" for w in words)
        message = {
            ErrorKind.UNSUPPORTED_RELATION: f"I can't tell where things are yet ({said}): say which one by its colour "
            f"or "
            f"type, e.g. {EXAMPLE_ANSWER}",
            ErrorKind.UNSUPPORTED_HISTORY: f"I don't remember earlier requests yet ({said}): say what you want, e.g. "
            '"the red ball"',
            ErrorKind.TWO_OBJECTS: "I can only fetch one object at a time: which one first?",
            ErrorKind.UNSUPPORTED_VERB: f"I can only pick things up and bring them, not {said}",
            ErrorKind.NONE_WANTED: "Then none of these is what you want",
            ErrorKind.NOT_AN_INSTRUCTION: f'{text.strip()!r} is not an instruction: say what to pick up, e.g. "pick up '
            f'the ball"',
        }.get(cast(ErrorKind, kind), f"I did not understand {text.strip()!r}")
        return Translation(text, None, [], 0.0, error=message, error_kind=kind)

    def _readers(self, model: Translation, reading: Reading, support: float | None) -> Translation:
        """Where the T5 and the reader differ: the reader's reading, acted on when the T5 does not stand against it
        (its ``support`` at least the calibrated agreement threshold), else offered for confirmation."""
        expr = reading.expression
        confirm = support is None or support < self.agreement_threshold - PROBABILITY_TIE
        return Translation(
            model.text,
            None if expr is None else canonical(factored(expr), self.voc),
            model.symbols,
            model.confidence,
            no_preference=reading.no_preference,
            confirm=confirm,
            support=support,
        )

    def same_meaning(self, model: Translation, reading: Reading) -> bool:
        return truth_table(model.expression, self.voc, model.no_preference) == truth_table(
            reading.expression, self.voc, reading.no_preference
        )

    def _finish(self, text: str, symbols: list[str], conf: float) -> Translation:
        if conf < self.threshold - PROBABILITY_TIE:
            return Translation(
                text,
                None,
                symbols,
                conf,
                error_kind=ErrorKind.UNSURE,
                error=f"I did not understand {text.strip()!r} well enough to act on it",
            )
        if symbols == [ANY_SYMBOL]:
            return Translation(text, None, symbols, conf, no_preference=True)
        try:
            expr = parse(" ".join(symbols))
            validate(expr, self.voc)
        except (ExprError, ValueError):
            return Translation(
                text, None, symbols, conf, error=f"I did not understand {text.strip()!r}", error_kind=ErrorKind.UNSURE
            )
        return Translation(text, canonical(expr, self.voc), symbols, conf)

    # --- artifacts -------------------------------------------------------------------------------------------

    def save(self, path: str | Path) -> None:
        """Write the weights and the sealed manifest as a new folder that replaces ``path`` at once."""

        def weights(p: Path) -> None:
            if isinstance(self.model, T5Arrays):
                save_arrays({k: np.ascontiguousarray(v) for k, v in self.model.w.items()}, str(p))
                return
            _t5_lite().save_weights(self.model, p)

        self.manifest = write_artifact(Path(path), self.manifest, {WEIGHTS: weights})

    @classmethod
    def load(cls, path: str | Path, world: str | None = None, backend: Backend | str = Backend.NUMPY) -> Translator:
        """Load a translator folder written by ``robotask train translator``, run by ``backend``: numpy
        (:class:`T5Arrays`, no torch import) or torch (:class:`~.t5_lite.T5Lite`); neither imports transformers."""
        path = Path(path)
        manifest = read_manifest(path, [WEIGHTS], "translator")
        voc = vocabulary(check_translator_manifest(manifest, path / "manifest.json", world))
        torch_wanted = Backend(backend) is Backend.TORCH
        if torch_wanted:
            torch_backend()
        try:
            config = TranslatorConfig(**manifest["config"])
            weights, t5 = read_weights(path / WEIGHTS, torch_wanted), manifest.get("t5") or default_lite_config(config)
            wrong = shape_mismatch(weights, t5, N_BYTE_IDS + len(output_symbols(voc)), config.d_ff)
            if wrong is not None:
                raise ModelError(
                    f"translator {path}: its weights do not match its manifest (the {voc.world}-attribute "
                    f"world's T5): {wrong}"
                )
            model = _t5_lite().T5Lite(weights, t5) if torch_wanted else T5Arrays(weights, t5)
            translator = cls(model, voc, manifest)
            translator.runner.encode(np.array([[EOS]]), np.array([[1]]))  # every weight the model needs is there
        except ModelError:
            raise
        except (SafetensorError, RuntimeError, KeyError, ValueError, TypeError, OSError) as exc:
            raise ModelError(f"corrupt translator {path}: {exc}") from None
        return translator

    @classmethod
    def from_pretrained(cls, path: str | Path, world: str) -> Translator:
        """A user's own local T5 checkpoint (``save_pretrained`` folder with its tokenizer). Its output symbols are
        looked up in the tokenizer's vocabulary, so it must have been fine-tuned to emit them."""
        from transformers import AutoTokenizer, T5ForConditionalGeneration

        path = Path(path)
        if not path.is_dir():
            raise ModelError(f"no checkpoint folder at {path}")
        try:
            model = T5ForConditionalGeneration.from_pretrained(str(path), local_files_only=True)
            tokenizer = AutoTokenizer.from_pretrained(str(path), local_files_only=True)
        except (OSError, ValueError, KeyError, TypeError, RuntimeError) as exc:  # what loading a folder raises
            raise ModelError(f"cannot load the T5 checkpoint at {path}: {exc}") from None
        voc = vocabulary(world)
        ids = {}
        for s in output_symbols(voc):
            pieces = cast(list, tokenizer.convert_tokens_to_ids([s]))
            if pieces and pieces[0] is not None and pieces[0] != tokenizer.unk_token_id:
                ids[s] = pieces[0]
        if not any(t in ids for t in voc.tokens):
            raise ModelError(
                f"the checkpoint at {path} has no tokens for the base tasks of the {world}-attribute world"
            )
        manifest = {"kind": "translator", "world": world, "source": str(path), "metrics": {}}
        translator = cls(model, voc, manifest, ids)
        translator.tokenizer = tokenizer
        translator.allowed = np.array([model.config.eos_token_id, *ids.values()])
        return translator
