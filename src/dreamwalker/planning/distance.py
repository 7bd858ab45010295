"""The distance function ``F_d`` of the paper's planner (section 3.3, eq. 9): for every node of an
environment graph (``world_model.graph``), the geodesic distance in metres from that node to the
goal the instruction describes.

The paper writes ``F_d(v, G, X) = MLP(v~)`` with ``V~ = GAT({[v, X]}_v, {[e_uv, u, X]}_{u,v})``:
a graph attention network over node embeddings ``v`` and edge embeddings ``e_uv``, each joined
with the instruction's sentence vector ``X``, then an MLP per node.

Why edges are the attention's sources
-------------------------------------
PyG's ``GATConv``/``GATv2Conv`` read edge features only inside the attention score; the message
a node receives is ``W x_u`` alone. A candidate node has no panorama of its own (zero features
today), so what it *is* is mostly *where it lies from its neighbours*: with edge features only
in the score, the direction and length of ``u -> v`` could reweight the messages but never enter
them, and two candidates predicted by the same visited node in opposite directions would get
the same message. So ``GATv2Conv`` is used in **bipartite mode** with the *directed edges as its
source set*:

- for each directed edge ``k = u -> v`` the source feature is
  ``s_k = act(Linear([e_uv, h_u, X]))`` (``[E, hidden]``): the eq. 9 edge input
  ``[e_uv, u, X]``, recomputed every layer from the current ``h_u``;
- the targets are the nodes, with state ``h_v`` (``[N, hidden]``), initially
  ``h_v = Linear([v_features, visited_flag, X])``: the eq. 9 node input ``[v, X]``, plus the
  visited/candidate flag (a candidate's zero row would otherwise be indistinguishable from a
  visited node that happened to see a dark panorama);
- the bipartite edge index is ``[edge id k, v]``: every directed edge feeds exactly its target;
- ``out = GATv2Conv((s, h), [k, v])`` is the attention-weighted sum, over the edges entering
  ``v``, of ``W_l s_k`` with weights ``softmax_k(a . LeakyReLU(W_l s_k + W_r h_v))`` (GATv2's
  dynamic attention), so the geometry is both in the score and in the message;
- ``h_v <- LayerNorm(h_v + act(out))``: a residual, so a node with no edges (a lone start node)
  keeps its state instead of being zeroed, and the depth can grow without the states drifting.

This is repeated ``num_layers`` times (each layer has its own weights). The activation between
the edge projection and GATv2's own ``lin_l`` keeps those two linear maps from collapsing into
one, so each message is a small MLP of ``(e_uv, h_u, X)``. Heads are **concatenated**, each
``hidden_dim / heads`` wide (as in a transformer), so the layer output is ``hidden_dim`` wide and
adds to ``h_v`` directly; ``hidden_dim`` must be divisible by ``heads``. No self loops are added:
the residual plays their part, and a self loop would have no edge geometry to carry.

Finally the per-node head: ``Linear([h_v, X], mlp_hidden) -> ReLU -> Linear(mlp_hidden, 1)``.
``X`` is given to the head again (``DistanceNetConfig.text_in_head``) so the text can act on the
distance directly rather than only through the graph layers.

Every ``Linear`` over a concatenation ``[a, ..., X]`` is computed as a sum of one linear map per
part, with the text part evaluated once per *graph* (``[G, .]``) and gathered to nodes or edges:
the same function as the concatenated ``Linear`` (same parameter count), but 256 graphs sharing
one instruction cost one text product, not one per edge.

Output and units
----------------
The output is the raw regression ``[N]`` in metres, **not clamped**: an untrained or badly
extrapolating network can return negative values; callers that need a distance should clamp at
0 (a softmax over ``-F_d`` does not need it). Inputs are used as given: edge features are
``(cos theta, sin theta, distance_m)`` in metres (eq. 2), node features whatever the perception
module produced (zero rows for candidates today, but nothing here relies on that).

Batching
--------
``collate_graphs`` stacks many ``GraphArrays`` into one ``GraphBatch`` (disjoint union, node ids
offset per graph) with one numpy concatenation per field; ``graph_text`` names, per graph, the
row of the sentence batch that is its instruction (all 0 for the planner, which scores many
imagined graphs of one instruction). Graphs are independent: the batched output equals the
per-graph outputs (up to float rounding), and relabelling nodes permutes the outputs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor, nn
from torch.nn import functional as F
from torch_geometric.nn import GATv2Conv

from ..nn_modes import eval_mode
from ..perception.text import TextEncoding
from ..world_model.graph import GraphArrays

EDGE_FEATURE_DIM = 3
"""``(cos theta, sin theta, distance_m)`` per directed edge (eq. 2)."""

ARCHITECTURES = ("gat", "transformer")
"""``DistanceNetConfig.architecture``'s choices."""


@dataclass(frozen=True)
class DistanceNetConfig:
    """Sizes of the distance network ``F_d`` (the feature and text widths are the model's
    constructor arguments, since they follow the perception and text encoders).

    hidden_dim: width of node states ``h_v`` and edge sources ``s_k``; divisible by ``heads``.
    heads: attention heads per layer, concatenated (each ``hidden_dim // heads`` wide).
    num_layers: graph attention layers (each with its own weights; >= 1).
    mlp_hidden: hidden width of the per-node distance head.
    dropout: dropout on the attention coefficients and in the head (training only).
    negative_slope: LeakyReLU slope of GATv2's attention score.
    text_in_head: also give the sentence vector ``X`` to the distance head.
    progress_inputs: beyond the paper, give every node how far the agent has come: its
        start-frame position ``(x, z)`` and distance from the start (each / 10 m) and the
        number of visited nodes of its graph (/ 10), beside its features.
    graph_readout: beyond the paper, give the distance head the mean node state of the whole
        graph too (two attention layers see two hops; the readout sees everything).
    token_grounding: beyond the paper, ground the instruction per token against each node's
        own view: every node's initial state also gets an attention read of its instruction's
        token states, queried by the node's features (``TokenGrounding``), so "the sofa" can
        meet the candidate that looks at a sofa; the pooled sentence alone gives every node
        of a graph the same text. The network then needs the token states (a
        ``perception.text.TextEncoding``), not only the sentence vector.
    text_gating: beyond the paper, let the instruction scale each node's state, not only add
        to it: the node's input state and its last layer's state are each multiplied by
        ``1 + tanh(W X)`` (a FiLM gate per graph, started at 1), so whether a node's view
        matches what the instruction names can be a product of the two, which an added text
        term reaches only through the ReLUs.
    """

    hidden_dim: int = 128
    heads: int = 4
    num_layers: int = 2
    mlp_hidden: int = 1024
    dropout: float = 0.0
    negative_slope: float = 0.2
    text_in_head: bool = True
    progress_inputs: bool = False
    graph_readout: bool = False
    token_grounding: bool = False
    text_gating: bool = False
    architecture: str = "gat"
    """``"gat"``: the paper's graph attention network (this module); ``"transformer"``,
    beyond the paper: the instruction-graph cross-modal transformer of
    ``planning.cross_modal_distance`` (it reads ``hidden_dim``, ``heads``, ``num_layers``,
    ``mlp_hidden`` and ``dropout``; the switches above belong to the graph network and are
    refused with it)."""

    @property
    def reads_tokens(self) -> bool:
        """Whether the network reads the instruction's token states (a ``TextEncoding``),
        not only its sentence vector."""
        return self.token_grounding or self.architecture == "transformer"

    def __post_init__(self) -> None:
        if self.architecture not in ARCHITECTURES:
            raise ValueError(
                f"architecture must be one of {', '.join(ARCHITECTURES)}, got {self.architecture!r}"
            )
        if self.architecture == "transformer":
            own = ("progress_inputs", "graph_readout", "token_grounding", "text_gating")
            chosen = [name for name in own if getattr(self, name)]
            if chosen:
                raise ValueError(
                    f"{', '.join(chosen)}: switches of the graph network, not of the "
                    "transformer (it reads positions, every token and a global token itself)"
                )
        if self.hidden_dim < 1 or self.heads < 1 or self.mlp_hidden < 1:
            raise ValueError("hidden_dim, heads and mlp_hidden must be >= 1")
        if self.hidden_dim % self.heads:
            raise ValueError(
                f"hidden_dim ({self.hidden_dim}) must be divisible by heads ({self.heads})"
            )
        if self.num_layers < 1:
            raise ValueError(f"num_layers must be >= 1, got {self.num_layers}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {self.dropout}")


# --------------------------------------------------------------------------------------------
# Batching.


@dataclass(frozen=True)
class GraphBatch:
    """A disjoint union of G graphs with N nodes and E directed edges in all.

    node_features: ``[N, F]`` float32 node features (eq. 1), graph after graph.
    positions: ``[N, 2]`` float32 start-frame ``(x, z)`` metres of the nodes.
    visited: ``[N]`` float32, 1 for visited nodes and 0 for candidates.
    edge_index: ``[2, E]`` int64 (source, target) into the batch's nodes (already offset).
    edge_features: ``[E, 3]`` float32 ``(cos theta, sin theta, distance_m)``.
    node_graph: ``[N]`` int64, the graph each node belongs to (``0 .. G-1``, non-decreasing).
    graph_text: ``[G]`` int64, the row of the sentence batch that is each graph's instruction.
    graph_offsets: ``[G + 1]`` int64; graph ``g``'s nodes are ``graph_offsets[g]:
        graph_offsets[g + 1]`` (so per-graph outputs are ``out[o[g]:o[g + 1]]``; see ``split``).
    num_graphs: G.
    """

    node_features: Tensor
    visited: Tensor
    edge_index: Tensor
    edge_features: Tensor
    node_graph: Tensor
    graph_text: Tensor
    graph_offsets: Tensor
    num_graphs: int
    positions: Tensor | None = None

    @property
    def num_nodes(self) -> int:
        """N."""
        return int(self.node_features.shape[0])

    @property
    def num_edges(self) -> int:
        """E (directed)."""
        return int(self.edge_index.shape[1])

    def to(self, device: torch.device | str) -> GraphBatch:
        """The same batch with every tensor on ``device``."""
        return GraphBatch(
            self.node_features.to(device),
            self.visited.to(device),
            self.edge_index.to(device),
            self.edge_features.to(device),
            self.node_graph.to(device),
            self.graph_text.to(device),
            self.graph_offsets.to(device),
            self.num_graphs,
            None if self.positions is None else self.positions.to(device),
        )

    def split(self, values: Tensor) -> list[Tensor]:
        """Per-node ``values`` ``[N, ...]`` cut into the G per-graph pieces ``[N_g, ...]``
        (views, in graph order)."""
        sizes = torch.diff(self.graph_offsets.cpu()).tolist()
        return list(torch.split(values, sizes, dim=0))


def collate_graphs(
    arrays: Sequence[GraphArrays], text_index: Sequence[int] | None = None
) -> GraphBatch:
    """Stack graphs into one ``GraphBatch``.

    ``arrays``: G >= 1 ``GraphArrays`` with the same feature width ``D``. ``text_index``: per
    graph, the row of the sentence batch ``[T, text_dim]`` holding its instruction (default: all
    0, one instruction for every graph). Cost: one ``np.concatenate`` per field and one
    ``torch.from_numpy`` per tensor (no per-node Python work), so 256 graphs of 30 nodes take a
    fraction of a millisecond plus a little Python per graph.
    """
    count = len(arrays)
    if count == 0:
        raise ValueError("collate_graphs needs at least one graph")
    if text_index is None:
        graph_text = np.zeros(count, dtype=np.int64)
    else:
        graph_text = np.asarray(text_index, dtype=np.int64).reshape(-1)
        if graph_text.shape[0] != count:
            raise ValueError(f"text_index has {graph_text.shape[0]} entries for {count} graphs")
        if (graph_text < 0).any():
            raise ValueError("text_index entries must be >= 0")
    features = [a.features for a in arrays]
    dims = {f.shape[1] for f in features}
    if len(dims) != 1:
        raise ValueError(f"all graphs must have the same feature width, got {sorted(dims)}")
    node_counts = np.fromiter((f.shape[0] for f in features), dtype=np.int64, count=count)
    edge_counts = np.fromiter((a.edge_index.shape[1] for a in arrays), dtype=np.int64, count=count)
    offsets = np.zeros(count + 1, dtype=np.int64)
    np.cumsum(node_counts, out=offsets[1:])
    edge_index = np.concatenate([a.edge_index for a in arrays], axis=1, dtype=np.int64)
    edge_index = edge_index.reshape(2, -1) + np.repeat(offsets[:-1], edge_counts)
    edge_features = np.concatenate(
        [a.edge_features for a in arrays], axis=0, dtype=np.float32
    ).reshape(-1, EDGE_FEATURE_DIM)
    return GraphBatch(
        node_features=torch.from_numpy(np.concatenate(features, axis=0, dtype=np.float32)),
        visited=torch.from_numpy(
            np.concatenate([a.visited_mask for a in arrays], axis=0, dtype=np.float32)
        ),
        edge_index=torch.from_numpy(edge_index),
        edge_features=torch.from_numpy(edge_features),
        node_graph=torch.from_numpy(np.repeat(np.arange(count, dtype=np.int64), node_counts)),
        graph_text=torch.from_numpy(graph_text),
        graph_offsets=torch.from_numpy(offsets),
        num_graphs=count,
        positions=torch.from_numpy(
            np.concatenate([a.positions for a in arrays], axis=0, dtype=np.float32).reshape(-1, 2)
        ),
    )


def check_network_widths(feature_dim: int, text_dim: int, outputs: int) -> None:
    """The constructor arguments every ``F_d`` network shares: ``outputs >= 1``, a feature
    width ``>= 0`` and a text width ``>= 1``; a ``ValueError`` names the bad one."""
    if outputs < 1:
        raise ValueError(f"outputs must be >= 1, got {outputs}")
    if feature_dim < 0 or text_dim < 1:
        raise ValueError(f"bad widths: feature_dim={feature_dim}, text_dim={text_dim}")


def check_batch_inputs(batch: GraphBatch, feature_dim: int, text_rows: int) -> None:
    """What every ``F_d`` network checks of a batch: its node features are ``feature_dim``
    wide and ``graph_text`` names only the ``text_rows`` instruction rows given."""
    if batch.node_features.shape[1] != feature_dim:
        raise ValueError(
            f"node features are {batch.node_features.shape[1]} wide, the network expects "
            f"{feature_dim}"
        )
    if batch.num_graphs and int(batch.graph_text.max()) >= text_rows:
        raise ValueError(
            f"graph_text names instruction row {int(batch.graph_text.max())}, but only "
            f"{text_rows} rows were given"
        )


# --------------------------------------------------------------------------------------------
# The network.


class _EdgeGATLayer(nn.Module):
    """One layer: edge sources ``act(Linear([e_uv, h_u, X]))`` -> bipartite ``GATv2Conv`` into
    the target nodes -> ``LayerNorm(h + act(out))``."""

    def __init__(self, hidden: int, text_dim: int, config: DistanceNetConfig) -> None:
        super().__init__()
        self.edge_geometry = nn.Linear(EDGE_FEATURE_DIM, hidden)
        self.edge_node = nn.Linear(hidden, hidden, bias=False)
        self.edge_text = nn.Linear(text_dim, hidden, bias=False)
        self.conv = GATv2Conv(
            (hidden, hidden),
            hidden // config.heads,
            heads=config.heads,
            concat=True,
            negative_slope=config.negative_slope,
            dropout=config.dropout,
            add_self_loops=False,
            share_weights=False,
        )
        self.norm = nn.LayerNorm(hidden)
        self.act = nn.ELU()

    def forward(
        self,
        h: Tensor,
        edge_features: Tensor,
        source: Tensor,
        target: Tensor,
        edge_graph: Tensor,
        graph_x: Tensor,
    ) -> Tensor:
        """``h`` ``[N, H]`` node states -> ``[N, H]``; ``source`` ``[E]`` edge sources u,
        ``target`` ``[E]`` the node v each edge feeds (the bipartite index is ``[edge id, v]``),
        ``edge_graph`` ``[E]``, ``graph_x`` ``[G, T]`` per-graph sentence vectors."""
        # Linear([e_uv, h_u, X]) as per-part maps, summed into one [E, H] buffer in place; the
        # geometry bias rides on the per-graph text term.
        s = self.edge_node(h).index_select(0, source)
        s.add_((self.edge_text(graph_x) + self.edge_geometry.bias).index_select(0, edge_graph))
        s = self.act(s.addmm_(edge_features, self.edge_geometry.weight.t()))
        out = edge_sourced_gatv2(self.conv, s, h, target)
        return self.norm(h + self.act(out))


def edge_sourced_gatv2(conv: GATv2Conv, s: Tensor, h: Tensor, target: Tensor) -> Tensor:
    """``conv((s, h), [arange(E), target])`` computed directly from ``conv``'s parameters:
    edge sources ``s`` ``[E, H_in]``, node states ``h`` ``[N, H_in]``, ``target`` ``[E]`` (the
    node each edge feeds) -> ``[N, heads * C]``.

    The same operations in the same order as torch-geometric's ``GATv2Conv.forward`` (bipartite,
    no self loops, concatenated heads, no edge attributes, no residual), so the outputs are
    equal bit for bit (``tests/test_distance_function.py``); what it leaves out is the
    message-passing machinery around them, which costs more than the arithmetic on the
    planner's graphs of a dozen nodes (a whole F_d call there: 1.30 ms, against 1.71 ms with
    ``GATv2Conv.forward``). Since every edge is its own source, the gather of sources is the
    identity and is skipped."""
    heads, channels = conv.heads, conv.out_channels
    x_l = conv.lin_l(s).view(-1, heads, channels)  # [E, heads, C]
    x_r = conv.lin_r(h).view(-1, heads, channels)  # [N, heads, C]
    score = F.leaky_relu(x_r.index_select(0, target) + x_l, conv.negative_slope)
    alpha = (score * conv.att).sum(dim=-1)  # [E, heads]
    # The softmax over the edges entering each node (torch_geometric.utils.softmax).
    num_nodes = h.shape[0]
    index = target.view(-1, 1).expand_as(alpha)
    # Starting from -inf with include_self is the same maximum as include_self=False (exact),
    # and it is what ONNX's ScatterElements can express.
    most = alpha.new_full((num_nodes, heads), float("-inf")).scatter_reduce_(
        0, index, alpha.detach(), reduce="amax", include_self=True
    )
    alpha = (alpha - most.index_select(0, target)).exp()
    total = alpha.new_zeros(num_nodes, heads).scatter_add_(0, index, alpha) + 1e-16
    alpha = alpha / total.index_select(0, target)
    alpha = F.dropout(alpha, p=conv.dropout, training=conv.training)
    message = x_l * alpha.unsqueeze(-1)
    out = message.new_zeros(num_nodes, heads, channels).scatter_add_(
        0, target.view(-1, 1, 1).expand_as(message), message
    )
    out = out.view(-1, heads * channels)
    return out if conv.bias is None else out + conv.bias


class TokenGrounding(nn.Module):
    """Per node, one attention read of its graph's instruction tokens: query ``Linear(node
    input)``, keys and values ``Linear(token state)``, scaled dot product over the real tokens
    (padding masked), added to the node's initial state through ``out``. With one instruction
    for every graph (the planner) the scores are one ``[N, L]`` product; otherwise each node
    reads its own row's keys."""

    def __init__(self, node_dim: int, text_dim: int, hidden: int):
        super().__init__()
        self.query = nn.Linear(node_dim, hidden)
        self.key = nn.Linear(text_dim, hidden, bias=False)
        self.value = nn.Linear(text_dim, hidden, bias=False)
        self.out = nn.Linear(hidden, hidden)
        self.scale = float(hidden) ** -0.5

    def forward(self, nodes: Tensor, tokens: Tensor, mask: Tensor, node_text: Tensor) -> Tensor:
        """``nodes`` ``[N, node_dim]``, ``tokens`` ``[T, L, text_dim]``, ``mask`` bool ``[T, L]``
        (True at real tokens), ``node_text`` ``[N]`` (each node's row) -> ``[N, hidden]``."""
        q = self.query(nodes) * self.scale  # [N, H]
        keys, values = self.key(tokens), self.value(tokens)  # [T, L, H]
        if tokens.shape[0] == 1:
            scores = q @ keys[0].t()  # [N, L]
            hide = ~mask[0].unsqueeze(0)
        else:
            keys = keys.index_select(0, node_text)
            values = values.index_select(0, node_text)
            scores = torch.einsum("nh,nlh->nl", q, keys)
            hide = ~mask.index_select(0, node_text)
        # An empty instruction (no real token) reads nothing: its weights are all zero.
        weights = torch.softmax(scores.masked_fill(hide, float("-inf")), dim=-1).nan_to_num(0.0)
        if tokens.shape[0] == 1:
            read = weights @ values[0]
        else:
            read = torch.einsum("nl,nlh->nh", weights, values)
        return self.out(read)


class DistanceNetwork(nn.Module):
    """``F_d`` (eq. 9): per-node predicted distance to the goal, in metres (raw, unclamped).

    ``feature_dim``: width ``F`` of the node features; ``text_dim``: width of the sentence
    vector ``X``. See the module docstring for the architecture."""

    def __init__(
        self,
        feature_dim: int,
        text_dim: int,
        config: DistanceNetConfig | None = None,
        outputs: int = 1,
    ):
        super().__init__()
        config = config or DistanceNetConfig()
        check_network_widths(feature_dim, text_dim, outputs)
        self.outputs = int(outputs)
        self.feature_dim = int(feature_dim)
        self.text_dim = int(text_dim)
        self.config = config
        hidden = config.hidden_dim
        # Linear([v_features, visited, X]) as a sum of per-part maps (see module docstring).
        extra = PROGRESS_INPUTS if config.progress_inputs else 0
        self.node_in = nn.Linear(feature_dim + 1 + extra, hidden)
        self.node_text = nn.Linear(text_dim, hidden, bias=False)
        self.grounding = (
            TokenGrounding(feature_dim + 1 + extra, text_dim, hidden)
            if config.token_grounding
            else None
        )
        self.layers = nn.ModuleList(
            _EdgeGATLayer(hidden, text_dim, config) for _ in range(config.num_layers)
        )
        self.gate_in = self.gate_out = None
        if config.text_gating:
            self.gate_in = nn.Linear(text_dim, hidden)
            self.gate_out = nn.Linear(text_dim, hidden)
            for gate in (self.gate_in, self.gate_out):  # start as no gate: 1 + tanh(0)
                nn.init.zeros_(gate.weight)
                nn.init.zeros_(gate.bias)
        # Head: Linear([h, X], mlp_hidden) -> ReLU -> Linear(mlp_hidden, 1).
        self.head_in = nn.Linear(hidden, config.mlp_hidden)
        self.head_text = (
            nn.Linear(text_dim, config.mlp_hidden, bias=False) if config.text_in_head else None
        )
        self.head_readout = (
            nn.Linear(hidden, config.mlp_hidden, bias=False) if config.graph_readout else None
        )
        self.head_dropout = nn.Dropout(config.dropout)
        self.head_out = nn.Linear(config.mlp_hidden, self.outputs)

    def forward(self, batch: GraphBatch, sentence: Tensor | TextEncoding) -> Tensor:
        """``batch`` of G graphs / N nodes and ``sentence`` ``[T, text_dim]`` float32 (the
        instructions' sentence vectors; graph g uses row ``batch.graph_text[g]``; a single
        ``[text_dim]`` vector is taken as T = 1) -> ``[N]`` predicted distances (m), unclamped;
        with ``outputs > 1``, ``[N, outputs]`` raw scores (the distance function's bin logits).
        With ``token_grounding``, ``sentence`` is the instructions' whole ``TextEncoding``
        (token states ``[T, L, text_dim]``, mask ``[T, L]``, sentence vectors)."""
        text = sentence if isinstance(sentence, TextEncoding) else None
        if self.grounding is not None and text is None:
            raise ValueError("token grounding needs the instructions' TextEncoding, not a vector")
        if text is not None:
            sentence = text.sentence
        if sentence.dim() == 1:
            sentence = sentence.unsqueeze(0)
        if sentence.dim() != 2 or sentence.shape[1] != self.text_dim:
            raise ValueError(f"sentence must be [T, {self.text_dim}], got {tuple(sentence.shape)}")
        check_batch_inputs(batch, self.feature_dim, sentence.shape[0])
        graph_x = sentence.index_select(0, batch.graph_text)  # [G, T]
        node_graph = batch.node_graph
        parts = [batch.node_features, batch.visited.to(sentence.dtype)[:, None]]
        if self.config.progress_inputs:
            parts.append(progress_inputs(batch).to(sentence.dtype))
        nodes = torch.cat(parts, 1)
        h = self.node_in(nodes)
        if self.gate_in is not None:
            h = h * (1.0 + torch.tanh(self.gate_in(graph_x))).index_select(0, node_graph)
        h = h + self.node_text(graph_x).index_select(0, node_graph)
        if self.grounding is not None:
            node_text = batch.graph_text.index_select(0, node_graph)
            h = h + self.grounding(nodes, text.tokens, text.mask, node_text)
        source, target = batch.edge_index[0], batch.edge_index[1]
        edge_graph = node_graph.index_select(0, target)
        for layer in self.layers:
            h = layer(h, batch.edge_features, source, target, edge_graph, graph_x)
        if self.gate_out is not None:
            h = h * (1.0 + torch.tanh(self.gate_out(graph_x))).index_select(0, node_graph)
        # Linear([h, X]) -> ReLU built in one [N, mlp_hidden] buffer (the largest activation).
        if self.head_text is not None:
            per_graph = self.head_text(graph_x) + self.head_in.bias
            z = per_graph.index_select(0, node_graph).addmm_(h, self.head_in.weight.t())
        else:
            z = self.head_in(h)
        if self.head_readout is not None:
            z = z + self.head_readout(graph_means(h, node_graph, batch.num_graphs))[node_graph]
        z = self.head_dropout(torch.relu_(z))
        out = self.head_out(z)
        return out.squeeze(-1) if self.outputs == 1 else out


PROGRESS_INPUTS = 4
"""Per node: start-frame ``x / 10``, ``z / 10``, distance from the start ``/ 10`` (m) and the
graph's visited-node count ``/ 10``."""


def progress_inputs(batch: GraphBatch) -> Tensor:
    """``[N, 4]`` float32 progress inputs of every node (see ``PROGRESS_INPUTS``)."""
    if batch.positions is None:
        raise ValueError("progress inputs need the nodes' positions in the batch")
    xz = batch.positions / 10.0
    radius = torch.linalg.vector_norm(xz, dim=1, keepdim=True)
    visited = torch.zeros(batch.num_graphs, dtype=xz.dtype, device=xz.device)
    visited.index_add_(0, batch.node_graph, batch.visited.to(xz.dtype))
    count = (visited / 10.0).index_select(0, batch.node_graph)[:, None]
    return torch.cat([xz, radius, count], dim=1)


def graph_means(h: Tensor, node_graph: Tensor, num_graphs: int) -> Tensor:
    """``[G, H]``: the mean of the node states ``h`` ``[N, H]`` of each graph."""
    sums = torch.zeros(num_graphs, h.shape[1], dtype=h.dtype, device=h.device)
    sums.index_add_(0, node_graph, h)
    counts = torch.zeros(num_graphs, dtype=h.dtype, device=h.device)
    counts.index_add_(0, node_graph, torch.ones_like(node_graph, dtype=h.dtype))
    return sums / counts.clamp_min(1.0)[:, None]


@torch.no_grad()
def predict_distances(
    model: DistanceNetwork,
    arrays_list: Sequence[GraphArrays],
    sentence,
    text_index: Sequence[int] | None = None,
) -> list[np.ndarray]:
    """Predicted distances (m) for many graphs in one batched call: per graph a float32
    ``[N_i]`` array (views of one buffer, in input order; raw, unclamped).

    ``sentence``: ``[T, text_dim]`` or ``[text_dim]`` (tensor or array), or a ``TextEncoding``
    (token grounding); ``text_index`` as in
    ``collate_graphs``. The model runs in eval mode (its previous mode is restored after)."""
    if len(arrays_list) == 0:
        return []
    parameter = next(model.parameters())
    if not isinstance(sentence, TextEncoding):
        sentence = torch.as_tensor(sentence, dtype=parameter.dtype, device=parameter.device)
    batch = collate_graphs(arrays_list, text_index).to(parameter.device)
    with eval_mode(model):
        out = model(batch, sentence)
    values = out.float().cpu().numpy()
    return np.split(values, batch.graph_offsets[1:-1].cpu().numpy())


__all__ = [
    "ARCHITECTURES",
    "DistanceNetConfig",
    "DistanceNetwork",
    "GraphBatch",
    "TokenGrounding",
    "collate_graphs",
    "edge_sourced_gatv2",
    "predict_distances",
]
