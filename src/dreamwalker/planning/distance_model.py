"""The distance function as agents use it: instruction encoder + graph network, with the
vocabulary and the input normalisation it was trained with.

``DistanceFunction`` maps an instruction (token ids) and environment graphs (``GraphArrays``,
node features from ``perception.node_features``) to a predicted geodesic distance in metres per
node. The pieces:

- ``perception.text.InstructionEncoder`` (GloVe-initialised embeddings, bi-LSTM) gives the
  sentence vector ``X`` ``[2H]``;
- node features are standardised with the training set's per-dimension mean and standard
  deviation (buffers saved with the weights), so visual features and semantic shares of very
  different scales enter the network alike;
- ``planning.distance.DistanceNetwork`` (eq. 9) predicts ``distance / distance_scale_m`` per
  node, multiplied back to metres here (a target of order 1 trains faster than one of order 10).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import torch
from torch import Tensor, nn

from ..data.schema import Vocabulary
from ..perception.node_features import NodeFeatureConfig
from ..perception.text import InstructionEncoder, InstructionEncoderConfig, encode_instructions
from ..world_model.graph import GraphArrays
from .distance import DistanceNetConfig, DistanceNetwork, GraphBatch, collate_graphs


@dataclass(frozen=True)
class DistanceFunctionConfig:
    """The whole ``F_d``: text encoder, graph network, node features, output scale."""

    text: InstructionEncoderConfig = field(default_factory=InstructionEncoderConfig)
    network: DistanceNetConfig = field(default_factory=DistanceNetConfig)
    node_features: NodeFeatureConfig = field(default_factory=NodeFeatureConfig)
    distance_scale_m: float = 10.0
    """The network predicts distance divided by this."""


class DistanceFunction(nn.Module):
    """``F_d``: ``(token ids, graphs) -> [N]`` metres.

    Args:
        config: the configuration.
        vocab: the instruction vocabulary (the training split's).
        feature_dim: node feature width ``F`` (``NodeFeatureConfig.feature_dim`` of the waypoint
            encoder's view width).
        glove: initialise the word embeddings from GloVe (``config.text.use_glove``); loading a
            checkpoint passes False, since the weights replace them anyway.
    """

    def __init__(
        self,
        config: DistanceFunctionConfig,
        vocab: Vocabulary,
        feature_dim: int,
        glove: bool = True,
    ):
        super().__init__()
        self.config = config
        self.vocab = vocab
        self.feature_dim = int(feature_dim)
        text_config = config.text if glove else replace(config.text, use_glove=False)
        self.text = InstructionEncoder.from_vocabulary(vocab, text_config)
        self.network = DistanceNetwork(feature_dim, self.text.output_dim, config.network)
        self.register_buffer("feature_mean", torch.zeros(feature_dim))
        self.register_buffer("feature_std", torch.ones(feature_dim))

    def set_feature_normalisation(self, mean: np.ndarray, std: np.ndarray) -> None:
        """Standardise node features with these ``[F]`` statistics (std floored at 1e-3)."""
        self.feature_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.feature_std.copy_(torch.as_tensor(np.maximum(std, 1e-3), dtype=torch.float32))

    def tokens(self, texts: Sequence[str]) -> Tensor:
        """Token ids ``[T, L]`` of instruction texts (UNK for unknown words)."""
        return encode_instructions(list(texts), self.vocab, self.config.text.max_tokens)

    def encode(self, token_ids: Tensor) -> Tensor:
        """Sentence vectors ``[T, 2H]`` of token ids ``[T, L]``."""
        return self.text(token_ids).sentence

    def distances(self, batch: GraphBatch, sentence: Tensor) -> Tensor:
        """Predicted distances ``[N]`` (m, unclamped) of a batch, given sentence vectors."""
        features = (batch.node_features - self.feature_mean) / self.feature_std
        normalised = replace(batch, node_features=features)
        return self.network(normalised, sentence) * self.config.distance_scale_m

    def forward(self, batch: GraphBatch, token_ids: Tensor) -> Tensor:
        """Predicted distances ``[N]`` (m) for a batch whose ``graph_text`` indexes rows of
        ``token_ids`` ``[T, L]``."""
        return self.distances(batch, self.encode(token_ids))

    @torch.no_grad()
    def sentence(self, text: str) -> Tensor:
        """The sentence vector ``[1, 2H]`` of one instruction (eval mode)."""
        was_training = self.training
        self.eval()
        try:
            return self.encode(self.tokens([text]))
        finally:
            self.train(was_training)

    @torch.no_grad()
    def predict(self, graphs: Sequence[GraphArrays], sentence: Tensor) -> list[np.ndarray]:
        """Per graph, the predicted distances ``[N_i]`` float32 (m) of its nodes, all graphs in
        one batched call with one instruction's ``sentence`` ``[1, 2H]`` (eval mode)."""
        if not graphs:
            return []
        was_training = self.training
        self.eval()
        try:
            batch = collate_graphs(graphs)
            values = self.distances(batch, sentence).numpy()
        finally:
            self.train(was_training)
        return np.split(values, batch.graph_offsets[1:-1].numpy())


__all__ = ["DistanceFunction", "DistanceFunctionConfig"]
