"""Inference-only T5 forward pass in plain torch, on the weights of a trained transformers T5.

Importing transformers' T5 pulls in much of torch's compiler and distributed stack (seconds at start-up); a
translation needs only the encoder, the decoder and the output layer, so the shipped translators run here. The
result equals ``T5ForConditionalGeneration`` (tests compare the logits).
"""

from __future__ import annotations

import math
from typing import Any

import torch
import torch.nn.functional as F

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


def lite_config(config: Any) -> dict:
    """The fields of a transformers ``T5Config`` that inference needs (stored in the translator's manifest)."""
    return {k: getattr(config, k) for k in LITE_KEYS}


def _bucket(relative: torch.Tensor, bidirectional: bool, num_buckets: int, max_distance: int) -> torch.Tensor:
    buckets = torch.zeros_like(relative)
    if bidirectional:
        num_buckets //= 2
        buckets = buckets + (relative > 0).long() * num_buckets
        relative = relative.abs()
    else:
        relative = -torch.minimum(relative, torch.zeros_like(relative))
    max_exact = num_buckets // 2
    is_small = relative < max_exact
    large = (
        max_exact
        + (
            torch.log(relative.float() / max_exact) / math.log(max_distance / max_exact) * (num_buckets - max_exact)
        ).long()
    )
    large = torch.minimum(large, torch.full_like(large, num_buckets - 1))
    return buckets + torch.where(is_small, relative, large)


EMBEDDINGS = ("shared.weight", "encoder.embed_tokens.weight", "decoder.embed_tokens.weight", "lm_head.weight")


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


def shape_mismatch(weights: dict[str, torch.Tensor], config: dict, vocab_size: int, d_ff: int) -> str | None:
    """What in ``weights`` disagrees with the architecture ``config`` describes (None when nothing does)."""
    expected = expected_shapes(config, vocab_size, d_ff)
    for name, tensor in sorted(weights.items()):
        if name not in expected:
            return f"a weight {name} that such a T5 does not have"
        if tuple(tensor.shape) != expected[name]:
            return f"{name} is {tuple(tensor.shape)}, where the manifest's architecture needs {expected[name]}"
    missing = sorted(n for n in expected if n not in EMBEDDINGS and n not in weights)
    if missing:
        return f"no weight {missing[0]}" + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else "")
    if not any(n in weights for n in EMBEDDINGS):
        return "no embedding"
    return None


class T5Lite:
    """Encoder and decoder of a T5 with ReLU feed-forward layers, from a state dict."""

    def __init__(self, weights: dict[str, torch.Tensor], config: dict) -> None:
        self.w, self.c = weights, config
        embed = next(
            weights[k]
            for k in ("shared.weight", "encoder.embed_tokens.weight", "decoder.embed_tokens.weight", "lm_head.weight")
            if k in weights
        )
        self.embed = embed
        self.lm_head = weights.get("lm_head.weight", embed)

    def _norm(self, x: torch.Tensor, key: str) -> torch.Tensor:
        var = x.pow(2).mean(-1, keepdim=True)
        return self.w[key] * (x * torch.rsqrt(var + self.c["layer_norm_epsilon"]))

    def _attention(self, prefix: str, x: torch.Tensor, kv: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
        b, n, _ = x.shape
        h, d = self.c["num_heads"], self.c["d_kv"]
        q = F.linear(x, self.w[prefix + ".q.weight"]).view(b, n, h, d).transpose(1, 2)
        k = F.linear(kv, self.w[prefix + ".k.weight"]).view(b, -1, h, d).transpose(1, 2)
        v = F.linear(kv, self.w[prefix + ".v.weight"]).view(b, -1, h, d).transpose(1, 2)
        att = torch.softmax(q @ k.transpose(2, 3) + bias, dim=-1)  # T5 does not scale q.k
        return F.linear((att @ v).transpose(1, 2).reshape(b, n, h * d), self.w[prefix + ".o.weight"])

    def _ff(self, prefix: str, x: torch.Tensor) -> torch.Tensor:
        return F.linear(torch.relu(F.linear(x, self.w[prefix + ".wi.weight"])), self.w[prefix + ".wo.weight"])

    def _position_bias(self, prefix: str, q_len: int, k_len: int, bidirectional: bool) -> torch.Tensor:
        rel = torch.arange(k_len)[None, :] - torch.arange(q_len)[:, None]
        buckets = _bucket(
            rel, bidirectional, self.c["relative_attention_num_buckets"], self.c["relative_attention_max_distance"]
        )
        return F.embedding(buckets, self.w[prefix + ".relative_attention_bias.weight"]).permute(2, 0, 1)[None]

    @torch.no_grad()
    def encode(self, input_ids: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        x = F.embedding(input_ids, self.embed)
        n = x.shape[1]
        pad = (1.0 - mask[:, None, None, :].float()) * torch.finfo(x.dtype).min
        bias = self._position_bias("encoder.block.0.layer.0.SelfAttention", n, n, True) + pad
        for i in range(self.c["num_layers"]):
            p = f"encoder.block.{i}.layer"
            h = self._norm(x, f"{p}.0.layer_norm.weight")
            x = x + self._attention(f"{p}.0.SelfAttention", h, h, bias)
            x = x + self._ff(f"{p}.1.DenseReluDense", self._norm(x, f"{p}.1.layer_norm.weight"))
        return self._norm(x, "encoder.final_layer_norm.weight")

    @torch.no_grad()
    def logits(self, encoded: torch.Tensor, mask: torch.Tensor, decoder_ids: torch.Tensor) -> torch.Tensor:
        x = F.embedding(decoder_ids, self.embed)
        n = x.shape[1]
        minimum = torch.finfo(x.dtype).min
        causal = torch.triu(torch.full((n, n), minimum), diagonal=1)[None, None]
        self_bias = self._position_bias("decoder.block.0.layer.0.SelfAttention", n, n, False) + causal
        cross_bias = (1.0 - mask[:, None, None, :].float()) * minimum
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
        return F.linear(x, self.lm_head)
