"""Inference-only T5 forward pass in plain torch, on the weights of a trained transformers T5: the ``--backend
torch`` path (the default numpy path is :mod:`.t5_arrays`).

Importing transformers' T5 pulls in much of torch's compiler and distributed stack (seconds at start-up); a
translation needs only the encoder, the decoder and the output layer. The result equals
``T5ForConditionalGeneration`` (tests compare the logits).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from safetensors.torch import save_file, save_model

from robotask.core.language.t5_arrays import EMBEDDINGS, LITE_KEYS, expected_shapes, lite_config, shape_mismatch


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


class T5Lite:
    """Encoder and decoder of a T5 with ReLU feed-forward layers, from a state dict."""

    def __init__(self, weights: dict[str, torch.Tensor], config: dict) -> None:
        self.w, self.c = weights, config
        embed = next(weights[k] for k in EMBEDDINGS if k in weights)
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


class TorchT5:
    """A torch T5 (:class:`T5Lite`, or a transformers ``T5ForConditionalGeneration`` in training and for a user's
    own checkpoint) behind the arrays-in, arrays-out interface the translator decodes with."""

    def __init__(self, model: Any) -> None:
        self.model = model

    @torch.no_grad()
    def encode(self, input_ids: np.ndarray, mask: np.ndarray) -> Any:
        ids, m = torch.from_numpy(input_ids), torch.from_numpy(mask)
        if isinstance(self.model, T5Lite):
            return self.model.encode(ids, m)
        return self.model.get_encoder()(input_ids=ids, attention_mask=m)

    @torch.no_grad()
    def logits(self, encoded: Any, mask: np.ndarray, decoder_ids: np.ndarray) -> np.ndarray:
        m, dec = torch.from_numpy(mask), torch.from_numpy(decoder_ids)
        if isinstance(self.model, T5Lite):
            return self.model.logits(encoded, m, dec).numpy()
        return self.model(encoder_outputs=encoded, attention_mask=m, decoder_input_ids=dec).logits.numpy()


def _sort_header_metadata(path: Path) -> None:
    """Put the ``__metadata__`` of a safetensors file (the names of tied weights, which ``save_model`` lists in
    an order that varies from process to process) in sorted order, so that the same weights give the same bytes
    and the same checksum. The header keeps its length: its entries are only reordered."""
    data = bytearray(path.read_bytes())
    n = int.from_bytes(data[:8], "little")
    header = json.loads(data[8 : 8 + n])
    if not header.get("__metadata__"):
        return
    header["__metadata__"] = dict(sorted(header["__metadata__"].items()))
    text = json.dumps(header, separators=(",", ":")).encode()
    if len(text) <= n:  # the same entries in another order: the same length, padded as the original is
        data[8 : 8 + n] = text.ljust(n, b" ")
        path.write_bytes(bytes(data))


def save_weights(model: Any, path: Path) -> None:
    """Write the weights of a torch T5 (a :class:`T5Lite` or transformers') as a safetensors file whose bytes depend
    on the weights alone."""
    if hasattr(model, "w"):  # a T5Lite
        save_file({k: v.contiguous() for k, v in model.w.items()}, str(path))
    else:
        save_model(model, str(path))
        _sort_header_metadata(path)


__all__ = ["LITE_KEYS", "T5Lite", "TorchT5", "expected_shapes", "lite_config", "save_weights", "shape_mismatch"]
