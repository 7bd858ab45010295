"""A cross-modal transformer for ``F_d``, beyond the paper: instruction tokens and graph nodes
read each other in every layer, in place of the pooled sentence vector and two hops of graph
attention (``planning.distance.DistanceNetwork``).

Why
---
The paper's ``F_d`` adds one sentence vector to every node and lets two graph attention layers
mix neighbours. That vector is the same for every node of a graph, so which part of the
instruction a node answers ("... into the lounge", "... stop by the brown table") can only be
read through ReLUs of sums, and two layers see two hops. Here, as in the graph encoders of
DUET and ETPNav, each node is a token that attends to the instruction's token states and to
every other node of its graph, with a global token per graph for what the whole walk says.

Tokens
------
- **Instruction tokens** ``[T, L, text_dim]``: the bi-LSTM's token states
  (``perception.text.TextEncoding``), projected to ``hidden_dim`` plus a sinusoidal encoding of
  the token's position, so the order of the instruction's parts is explicit, not only carried
  by the LSTM.
- **Node tokens** ``[N, hidden]``: ``Linear([features, visited, x / 10, z / 10, r / 10,
  order / 10])``, the node's features standardised by ``DistanceFunction``, its
  visited/candidate flag, its start-frame position and distance from the start (m / 10) and
  its index in the graph (nodes are numbered in the order the walk added them, so the index
  is how early the node was found). The graph arrays carry no imagined flag: imagined
  nodes enter as visited ones with imagined features, as in the paper's ``F_d``.
- **A global token** per graph: a learned vector plus ``Linear(sentence)``.

Layers (pre-LayerNorm, residual, ``num_layers`` of them)
--------------------------------------------------------
1. Self-attention over the graph's global and node tokens. The score of node ``u`` for node
   ``v`` gets a learned per-head bias for "``u`` and ``v`` share an edge" and minus a learned
   positive per-head slope times their distance ``|p_u - p_v| / 10 m``, so the geometry that
   the paper's edge features carry enters every head; the global token has neither bias.
   Nodes of other graphs and padding are masked.
2. Cross-attention of every graph token to its instruction's tokens (padding masked).
3. A feed-forward block ``Linear(hidden, 4 hidden) -> GELU -> Linear(4 hidden, hidden)``.

Head: ``Linear([h_v, h_global, X], mlp_hidden) -> ReLU -> Linear(mlp_hidden, outputs)`` per
node, ``X`` the sentence vector; the output is what ``DistanceNetwork`` gives (scaled distances
or bin logits).

Batching
--------
Graphs are padded to the largest one of the batch (``[G, 1 + M, hidden]``), so a call costs
``G (1 + M)^2`` scores per head and layer; the planner's graphs have a few dozen nodes. With
one instruction for every graph (the planner) the token keys are computed once and shared.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from ..perception.text import TextEncoding
from .distance import DistanceNetConfig, GraphBatch, check_batch_inputs, check_network_widths

NODE_EXTRA_INPUTS = 5
"""Per node beside its features: the visited flag, ``x / 10``, ``z / 10``, distance from the
start ``/ 10`` (m) and its index in the graph ``/ 10``."""

POSITION_SCALE_M = 10.0
"""Metres per unit of the position inputs and of the distance bias."""


def sinusoidal_positions(length: int, width: int, device=None, dtype=torch.float32) -> Tensor:
    """``[length, width]`` sinusoidal position encodings (sines in the even columns, cosines in
    the odd ones, wavelengths from 2 pi to 10000 * 2 pi), as in "Attention is all you need"."""
    position = torch.arange(length, device=device, dtype=dtype)[:, None]
    half = (width + 1) // 2
    rate = torch.exp(
        torch.arange(half, device=device, dtype=dtype) * (-math.log(10000.0) / max(half, 1))
    )
    angles = position * rate[None, :]
    table = torch.zeros(length, 2 * half, device=device, dtype=dtype)
    table[:, 0::2] = torch.sin(angles)
    table[:, 1::2] = torch.cos(angles)
    return table[:, :width]


class _Attention(nn.Module):
    """Multi-head scaled dot-product attention of queries ``[G, S, H]`` over keys/values
    ``[G or 1, K, H]`` with an additive score bias ``[G, heads or 1, S, K]`` (``-inf`` hides)."""

    def __init__(self, hidden: int, heads: int, dropout: float):
        super().__init__()
        self.heads = heads
        self.query = nn.Linear(hidden, hidden)
        self.key = nn.Linear(hidden, hidden)
        self.value = nn.Linear(hidden, hidden)
        self.out = nn.Linear(hidden, hidden)
        self.dropout = dropout

    def split(self, x: Tensor) -> Tensor:
        """``[B, S, H]`` -> ``[B, heads, S, H / heads]``."""
        b, s, h = x.shape
        return x.view(b, s, self.heads, h // self.heads).transpose(1, 2)

    def forward(self, queries: Tensor, keys: Tensor, bias: Tensor) -> Tensor:
        """``queries`` ``[G, S, H]``, ``keys`` ``[G or 1, K, H]`` (also the values), ``bias``
        broadcastable to ``[G, heads, S, K]`` -> ``[G, S, H]``."""
        g, s, h = queries.shape
        q = self.split(self.query(queries))
        k = self.split(self.key(keys)).expand(g, -1, -1, -1)
        v = self.split(self.value(keys)).expand(g, -1, -1, -1)
        p = self.dropout if self.training else 0.0
        read = F.scaled_dot_product_attention(q, k, v, attn_mask=bias, dropout_p=p)
        return self.out(read.transpose(1, 2).reshape(g, s, h))


class _CrossModalLayer(nn.Module):
    """Graph self-attention, cross-attention to the instruction, feed-forward; each pre-LN and
    residual."""

    def __init__(self, hidden: int, heads: int, dropout: float):
        super().__init__()
        self.self_norm = nn.LayerNorm(hidden)
        self.self_attention = _Attention(hidden, heads, dropout)
        self.cross_norm = nn.LayerNorm(hidden)
        self.cross_attention = _Attention(hidden, heads, dropout)
        self.ffn_norm = nn.LayerNorm(hidden)
        self.ffn = nn.Sequential(
            nn.Linear(hidden, 4 * hidden), nn.GELU(), nn.Linear(4 * hidden, hidden)
        )
        self.drop = nn.Dropout(dropout)
        # Graph geometry per head: a bias for an edge, a slope for distance (softplus > 0).
        self.edge_bias = nn.Parameter(torch.zeros(heads))
        self.distance_slope = nn.Parameter(torch.zeros(heads))

    def graph_bias(self, adjacency: Tensor, distance: Tensor, hide: Tensor) -> Tensor:
        """``[G, heads, S, S]`` additive scores from ``adjacency`` and ``distance`` ``[G, S, S]``
        (float; zero in the global token's row and column) and ``hide`` bool ``[G, S, S]``."""
        bias = adjacency[:, None] * self.edge_bias[None, :, None, None]
        bias = bias - distance[:, None] * F.softplus(self.distance_slope)[None, :, None, None]
        return bias.masked_fill(hide[:, None], float("-inf"))

    def forward(self, x: Tensor, graph_bias: Tensor, tokens: Tensor, token_bias: Tensor):
        """``x`` ``[G, S, H]`` graph tokens, ``graph_bias`` ``[G, heads, S, S]``, ``tokens``
        ``[G or 1, L, H]`` instruction tokens, ``token_bias`` ``[G or 1, 1, 1, L]`` ->
        ``[G, S, H]``."""
        y = self.self_norm(x)
        x = x + self.drop(self.self_attention(y, y, graph_bias))
        x = x + self.drop(self.cross_attention(self.cross_norm(x), tokens, token_bias))
        return x + self.drop(self.ffn(self.ffn_norm(x)))


class CrossModalDistanceNetwork(nn.Module):
    """``F_d`` as a cross-modal transformer (module docstring): ``(GraphBatch, TextEncoding)
    -> [N]`` scaled distances, or ``[N, outputs]`` raw scores. ``feature_dim``: node feature
    width ``F``; ``text_dim``: width of the token states and the sentence vector.

    It reads ``hidden_dim``, ``heads``, ``num_layers``, ``mlp_hidden`` and ``dropout`` of the
    ``DistanceNetConfig``; the graph network's own switches do not apply (the config refuses
    them with this architecture)."""

    def __init__(
        self,
        feature_dim: int,
        text_dim: int,
        config: DistanceNetConfig | None = None,
        outputs: int = 1,
    ):
        super().__init__()
        config = config or DistanceNetConfig(architecture="transformer")
        check_network_widths(feature_dim, text_dim, outputs)
        self.feature_dim = int(feature_dim)
        self.text_dim = int(text_dim)
        self.outputs = int(outputs)
        self.config = config
        hidden = config.hidden_dim
        self.node_in = nn.Linear(feature_dim + NODE_EXTRA_INPUTS, hidden)
        self.token_in = nn.Linear(text_dim, hidden)
        self.global_start = nn.Parameter(torch.zeros(hidden))
        self.global_text = nn.Linear(text_dim, hidden, bias=False)
        self.layers = nn.ModuleList(
            _CrossModalLayer(hidden, config.heads, config.dropout) for _ in range(config.num_layers)
        )
        self.final_norm = nn.LayerNorm(hidden)
        self.head_node = nn.Linear(hidden, config.mlp_hidden)
        self.head_global = nn.Linear(hidden, config.mlp_hidden, bias=False)
        self.head_text = nn.Linear(text_dim, config.mlp_hidden, bias=False)
        self.head_dropout = nn.Dropout(config.dropout)
        self.head_out = nn.Linear(config.mlp_hidden, self.outputs)

    def _check(self, batch: GraphBatch, text) -> TextEncoding:
        if not isinstance(text, TextEncoding):
            raise ValueError("the cross-modal F_d needs the instructions' TextEncoding")
        if text.tokens.dim() != 3 or text.tokens.shape[2] != self.text_dim:
            raise ValueError(
                f"token states must be [T, L, {self.text_dim}], got {tuple(text.tokens.shape)}"
            )
        if batch.positions is None:
            raise ValueError("the cross-modal F_d needs the nodes' positions in the batch")
        check_batch_inputs(batch, self.feature_dim, text.tokens.shape[0])
        return text

    def forward(self, batch: GraphBatch, text: TextEncoding) -> Tensor:
        """``batch`` of G graphs / N nodes, ``text`` the instructions' ``TextEncoding``
        (graph g reads row ``batch.graph_text[g]``) -> ``[N]`` or ``[N, outputs]``."""
        text = self._check(batch, text)
        dtype = text.tokens.dtype
        device = batch.node_features.device
        g, n = batch.num_graphs, batch.num_nodes
        node_graph = batch.node_graph
        local = torch.arange(n, device=device) - batch.graph_offsets[:-1].index_select(
            0, node_graph
        )
        sizes = torch.diff(batch.graph_offsets)
        m = int(sizes.max()) if g else 0
        s = m + 1  # the global token first

        # Node tokens.
        xz = batch.positions.to(dtype) / POSITION_SCALE_M
        extra = torch.cat(
            [
                batch.visited.to(dtype)[:, None],
                xz,
                torch.linalg.vector_norm(xz, dim=1, keepdim=True),
                local.to(dtype)[:, None] / 10.0,
            ],
            dim=1,
        )
        nodes = self.node_in(torch.cat([batch.node_features.to(dtype), extra], dim=1))
        graph_x = text.sentence.index_select(0, batch.graph_text)  # [G, text_dim]
        x = nodes.new_zeros(g, s, nodes.shape[1])
        x[:, 0] = self.global_start + self.global_text(graph_x)
        x[node_graph, local + 1] = nodes

        # Geometry between the graph's tokens: adjacency, distance, what is hidden.
        slot = local + 1
        adjacency = x.new_zeros(g, s, s)
        source, target = batch.edge_index[0], batch.edge_index[1]
        adjacency[node_graph.index_select(0, target), slot[source], slot[target]] = 1.0
        dense_xz = x.new_zeros(g, s, 2)
        dense_xz[node_graph, slot] = xz
        distance = torch.cdist(dense_xz, dense_xz)
        distance[:, 0, :] = 0.0
        distance[:, :, 0] = 0.0
        real = torch.zeros(g, s, dtype=torch.bool, device=device)
        real[:, 0] = True
        real[node_graph, slot] = True
        hide = ~(real[:, :, None] & real[:, None, :])
        hide[~real, 0] = False  # padding rows read the global token (never used; no NaN)

        # Instruction tokens, shared when every graph reads one instruction.
        length = text.tokens.shape[1]
        tokens = self.token_in(text.tokens) + sinusoidal_positions(
            length, self.config.hidden_dim, device=device, dtype=dtype
        )
        token_hide = ~text.mask
        # An empty instruction reads its first (all-zero) state, so no row is all hidden.
        token_hide[:, 0] &= text.mask.any(dim=1)
        if text.tokens.shape[0] != 1:
            tokens = tokens.index_select(0, batch.graph_text)
            token_hide = token_hide.index_select(0, batch.graph_text)
        token_bias = torch.zeros(token_hide.shape, dtype=dtype, device=device)
        token_bias = token_bias.masked_fill(token_hide, float("-inf"))[:, None, None, :]

        for layer in self.layers:
            x = layer(x, layer.graph_bias(adjacency, distance, hide), tokens, token_bias)
        x = self.final_norm(x)

        h = x[node_graph, slot]  # [N, H]
        per_graph = self.head_global(x[:, 0]) + self.head_text(graph_x) + self.head_node.bias
        z = per_graph.index_select(0, node_graph).addmm_(h, self.head_node.weight.t())
        z = self.head_dropout(torch.relu_(z))
        out = self.head_out(z)
        return out.squeeze(-1) if self.outputs == 1 else out


__all__ = ["CrossModalDistanceNetwork", "sinusoidal_positions"]
