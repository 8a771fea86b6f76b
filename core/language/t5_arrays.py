"""Inference-only T5 forward pass in numpy, on the weights of a trained transformers T5: what ``translate``,
``say`` and ``chat`` run (no torch import). The result equals :class:`~.t5_lite.T5Lite`, the same pass in torch,
up to float rounding (tests compare the logits and every translation of the held-out and outside sets).

Also the shape of a T5's weights (:func:`expected_shapes`, :func:`shape_mismatch`), which both passes check.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

LITE_KEYS = (
    "d_model",
    "d_kv",
    "num_heads",
    "num_layers",
    "num_decoder_layers",
    "relative_attention_num_buckets",
    "relative_attention_max_distance",
    "layer_norm_epsilon",
    "scale_decoder_outputs",
)
EMBEDDINGS = ("shared.weight", "encoder.embed_tokens.weight", "decoder.embed_tokens.weight", "lm_head.weight")
FLOAT_MIN = np.finfo(np.float32).min


def lite_config(config: Any) -> dict:
    """The fields of a transformers ``T5Config`` that inference needs (stored in the translator's manifest)."""
    return {k: getattr(config, k) for k in LITE_KEYS}


def expected_shapes(config: dict, vocab_size: int, d_ff: int) -> dict[str, tuple[int, ...]]:
    """The shape of every weight a T5 of ``config`` has (the embeddings under each name they may be saved as)."""
    d, inner, buckets = (
        config["d_model"],
        config["num_heads"] * config["d_kv"],
        config["relative_attention_num_buckets"],
    )
    shapes: dict[str, tuple[int, ...]] = {name: (vocab_size, d) for name in EMBEDDINGS}
    attention = {f"{w}.weight": (inner, d) for w in "qkv"} | {"o.weight": (d, inner)}
    ff = {"DenseReluDense.wi.weight": (d_ff, d), "DenseReluDense.wo.weight": (d, d_ff), "layer_norm.weight": (d,)}
    for stack, layers, parts in (
        ("encoder", config["num_layers"], ("SelfAttention",)),
        ("decoder", config["num_decoder_layers"], ("SelfAttention", "EncDecAttention")),
    ):
        for i in range(layers):
            for j, part in enumerate(parts):
                prefix = f"{stack}.block.{i}.layer.{j}"
                shapes |= {f"{prefix}.{part}.{k}": v for k, v in attention.items()}
                shapes[f"{prefix}.layer_norm.weight"] = (d,)
                if i == 0 and part == "SelfAttention":
                    shapes[f"{prefix}.{part}.relative_attention_bias.weight"] = (buckets, config["num_heads"])
            shapes |= {f"{stack}.block.{i}.layer.{len(parts)}.{k}": v for k, v in ff.items()}
        shapes[f"{stack}.final_layer_norm.weight"] = (d,)
    return shapes


def shape_mismatch(weights: dict[str, Any], config: dict, vocab_size: int, d_ff: int) -> str | None:
    """What in ``weights`` (numpy arrays or torch tensors) disagrees with the architecture ``config`` describes:
    a weight it does not have or lacks, a shape, a dtype other than float32 (None when nothing does)."""
    expected = expected_shapes(config, vocab_size, d_ff)
    for name, tensor in sorted(weights.items()):
        if name not in expected:
            return f"a weight {name} that such a T5 does not have"
        if tuple(tensor.shape) != expected[name]:
            return f"{name} is {tuple(tensor.shape)}, where the manifest's architecture needs {expected[name]}"
        if (dtype := str(tensor.dtype).removeprefix("torch.")) != "float32":
            return f"{name} holds {dtype}, where the T5 needs float32"
    missing = sorted(n for n in expected if n not in EMBEDDINGS and n not in weights)
    if missing:
        return f"no weight {missing[0]}" + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else "")
    if not any(n in weights for n in EMBEDDINGS):
        return "no embedding"
    return None


def relative_buckets(relative: np.ndarray, bidirectional: bool, num_buckets: int, max_distance: int) -> np.ndarray:
    """T5's bucket of each relative position (key minus query), as transformers computes it."""
    buckets = np.zeros_like(relative)
    if bidirectional:
        num_buckets //= 2
        buckets = buckets + (relative > 0).astype(relative.dtype) * num_buckets
        relative = np.abs(relative)
    else:
        relative = -np.minimum(relative, 0)
    max_exact = num_buckets // 2
    is_small = relative < max_exact
    with np.errstate(divide="ignore", invalid="ignore"):  # log(0) where the position is small (not used there)
        scaled = np.log(relative.astype(np.float32) / max_exact) / math.log(max_distance / max_exact)
        large = max_exact + np.nan_to_num(scaled * (num_buckets - max_exact), neginf=0.0).astype(relative.dtype)
    large = np.minimum(large, num_buckets - 1)
    return buckets + np.where(is_small, relative, large)


def log_softmax(x: np.ndarray) -> np.ndarray:
    """log softmax over the last axis, computed as torch computes it (the maximum taken out first)."""
    shifted = x - x.max(axis=-1, keepdims=True)
    return shifted - np.log(np.exp(shifted).sum(axis=-1, keepdims=True))


def _linear(x: np.ndarray, w: np.ndarray) -> np.ndarray:
    return x @ w.T


def _softmax(x: np.ndarray) -> np.ndarray:
    e = np.exp(x - x.max(axis=-1, keepdims=True))
    return e / e.sum(axis=-1, keepdims=True)


class T5Arrays:
    """Encoder and decoder of a T5 with ReLU feed-forward layers, from its weights as numpy arrays."""

    def __init__(self, weights: dict[str, np.ndarray], config: dict) -> None:
        self.w, self.c = weights, config
        self.embed = next(weights[k] for k in EMBEDDINGS if k in weights)
        self.lm_head = weights.get("lm_head.weight", self.embed)
        self._bias_cache: dict[tuple, np.ndarray] = {}

    def _norm(self, x: np.ndarray, key: str) -> np.ndarray:
        var = (x * x).mean(axis=-1, keepdims=True)
        return self.w[key] * (x * (1 / np.sqrt(var + np.float32(self.c["layer_norm_epsilon"]))))

    def _attention(self, prefix: str, x: np.ndarray, kv: np.ndarray, bias: np.ndarray) -> np.ndarray:
        b, n, _ = x.shape
        h, d = self.c["num_heads"], self.c["d_kv"]
        q = _linear(x, self.w[prefix + ".q.weight"]).reshape(b, n, h, d).transpose(0, 2, 1, 3)
        k = _linear(kv, self.w[prefix + ".k.weight"]).reshape(b, -1, h, d).transpose(0, 2, 1, 3)
        v = _linear(kv, self.w[prefix + ".v.weight"]).reshape(b, -1, h, d).transpose(0, 2, 1, 3)
        att = _softmax(q @ k.transpose(0, 1, 3, 2) + bias)  # T5 does not scale q.k
        return _linear((att @ v).transpose(0, 2, 1, 3).reshape(b, n, h * d), self.w[prefix + ".o.weight"])

    def _ff(self, prefix: str, x: np.ndarray) -> np.ndarray:
        return _linear(np.maximum(_linear(x, self.w[prefix + ".wi.weight"]), 0), self.w[prefix + ".wo.weight"])

    def _position_bias(self, prefix: str, q_len: int, k_len: int, bidirectional: bool) -> np.ndarray:
        key = (prefix, q_len, k_len, bidirectional)
        if key not in self._bias_cache:
            rel = np.arange(k_len)[None, :] - np.arange(q_len)[:, None]
            buckets = relative_buckets(
                rel, bidirectional, self.c["relative_attention_num_buckets"], self.c["relative_attention_max_distance"]
            )
            table = self.w[prefix + ".relative_attention_bias.weight"]
            self._bias_cache[key] = table[buckets].transpose(2, 0, 1)[None]
        return self._bias_cache[key]

    def encode(self, input_ids: np.ndarray, mask: np.ndarray) -> np.ndarray:
        x = self.embed[input_ids]
        n = x.shape[1]
        pad = (np.float32(1.0) - mask[:, None, None, :].astype(np.float32)) * FLOAT_MIN
        bias = self._position_bias("encoder.block.0.layer.0.SelfAttention", n, n, True) + pad
        for i in range(self.c["num_layers"]):
            p = f"encoder.block.{i}.layer"
            h = self._norm(x, f"{p}.0.layer_norm.weight")
            x = x + self._attention(f"{p}.0.SelfAttention", h, h, bias)
            x = x + self._ff(f"{p}.1.DenseReluDense", self._norm(x, f"{p}.1.layer_norm.weight"))
        return self._norm(x, "encoder.final_layer_norm.weight")

    def logits(self, encoded: np.ndarray, mask: np.ndarray, decoder_ids: np.ndarray) -> np.ndarray:
        x = self.embed[decoder_ids]
        n = x.shape[1]
        causal = np.triu(np.full((n, n), FLOAT_MIN, dtype=np.float32), k=1)[None, None]
        self_bias = self._position_bias("decoder.block.0.layer.0.SelfAttention", n, n, False) + causal
        cross_bias = (np.float32(1.0) - mask[:, None, None, :].astype(np.float32)) * FLOAT_MIN
        for i in range(self.c["num_decoder_layers"]):
            p = f"decoder.block.{i}.layer"
            h = self._norm(x, f"{p}.0.layer_norm.weight")
            x = x + self._attention(f"{p}.0.SelfAttention", h, h, self_bias)
            h = self._norm(x, f"{p}.1.layer_norm.weight")
            x = x + self._attention(f"{p}.1.EncDecAttention", h, encoded, cross_bias)
            x = x + self._ff(f"{p}.2.DenseReluDense", self._norm(x, f"{p}.2.layer_norm.weight"))
        x = self._norm(x, "decoder.final_layer_norm.weight")
        if self.c["scale_decoder_outputs"]:
            x = x * self.c["d_model"] ** -0.5
        return _linear(x, self.lm_head)


__all__ = [
    "EMBEDDINGS",
    "LITE_KEYS",
    "T5Arrays",
    "expected_shapes",
    "lite_config",
    "log_softmax",
    "relative_buckets",
    "shape_mismatch",
]
