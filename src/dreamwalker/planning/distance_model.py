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
  node, multiplied back to metres here (a target of order 1 trains faster than one of order 10);
  or, with ``network.architecture = "transformer"`` (beyond the paper),
  ``planning.cross_modal_distance.CrossModalDistanceNetwork``, which reads every token state.

Two outputs (``DistanceFunctionConfig.output``):

- ``"regression"`` (the paper's L2 regression): one number per node, the distance.
- ``"distribution"`` (beyond the paper, for a calibrated stop): logits over ``bins`` distance
  bins of ``bin_width_m`` (``[0, w), [w, 2w), ...``, the last one open-ended), trained by
  cross-entropy against the true distance smeared by a Gaussian of ``label_sigma_m`` (the
  "HL-Gauss" classification loss). The distance is the distribution's mean (bin centres; the
  last bin counts at its centre), and the **stop probability** ``P(d < stop_radius_m)`` is the
  mass of the bins below the radius (the radius must be a bin edge). The search's stop reward
  is its expectation (``planning.mcts.stop_value``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import torch
from torch import Tensor, nn

from ..actions import SUCCESS_DISTANCE_M
from ..data.schema import Vocabulary
from ..nn_modes import eval_mode
from ..perception.node_features import NodeFeatureConfig
from ..perception.text import (
    InstructionEncoder,
    InstructionEncoderConfig,
    TextEncoding,
    encode_instructions,
    encode_open_instructions,
)
from ..world_model.graph import GraphArrays
from .cross_modal_distance import CrossModalDistanceNetwork
from .distance import DistanceNetConfig, DistanceNetwork, GraphBatch, collate_graphs

OUTPUTS = ("regression", "distribution")


@dataclass(frozen=True)
class DistanceFunctionConfig:
    """The whole ``F_d``: text encoder, graph network, node features, output scale."""

    text: InstructionEncoderConfig = field(default_factory=InstructionEncoderConfig)
    network: DistanceNetConfig = field(default_factory=DistanceNetConfig)
    node_features: NodeFeatureConfig = field(default_factory=NodeFeatureConfig)
    distance_scale_m: float = 10.0
    """The network predicts distance divided by this (regression output)."""
    output: str = "regression"
    """``"regression"`` or ``"distribution"`` (see the module docstring)."""
    bins: int = 50
    """Distance bins of the distribution output."""
    bin_width_m: float = 0.5
    label_sigma_m: float = 0.5
    """Standard deviation (m) of the Gaussian that smears each training label over the bins."""
    stop_radius_m: float = SUCCESS_DISTANCE_M
    """The stop probability's radius (m); a bin edge."""

    def __post_init__(self) -> None:
        if self.output not in OUTPUTS:
            raise ValueError(f"output must be one of {', '.join(OUTPUTS)}, got {self.output!r}")
        if self.output == "distribution":
            edges = self.stop_radius_m / self.bin_width_m
            if self.bins < 2 or abs(edges - round(edges)) > 1e-6 or round(edges) >= self.bins:
                raise ValueError(
                    f"stop_radius_m ({self.stop_radius_m}) must be a bin edge below the last "
                    f"of {self.bins} bins of {self.bin_width_m} m"
                )

    @property
    def bin_centres_m(self) -> np.ndarray:
        """``[bins]`` float32 centres (m) of the distribution's bins."""
        return (np.arange(self.bins, dtype=np.float32) + 0.5) * self.bin_width_m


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
        outputs = config.bins if config.output == "distribution" else 1
        network_class = (
            CrossModalDistanceNetwork
            if config.network.architecture == "transformer"
            else DistanceNetwork
        )
        self.network = network_class(feature_dim, self.text.output_dim, config.network, outputs)
        self.register_buffer("feature_mean", torch.zeros(feature_dim))
        self.register_buffer("feature_std", torch.ones(feature_dim))
        self._centres = torch.from_numpy(config.bin_centres_m)
        self._stop_bins = int(round(config.stop_radius_m / config.bin_width_m))

    def open_vocabulary(self) -> None:
        """From now on, read the words outside the vocabulary that GloVe knows through the
        bridge (``perception.text``), keeping every trained weight: the instruction encoder is
        rebuilt with ``open_vocabulary`` and the trained state copied in. Needs the GloVe
        package; a no-op when the encoder already has the open vocabulary."""
        if self.text.glove is not None:
            return
        config = replace(self.config.text, open_vocabulary=True, use_glove=False)
        encoder = InstructionEncoder.from_vocabulary(self.vocab, config)
        encoder.load_state_dict(self.text.state_dict())
        encoder.train(self.text.training)
        self.text = encoder
        self.config = replace(self.config, text=replace(self.config.text, open_vocabulary=True))

    @property
    def has_stop(self) -> bool:
        """Whether this ``F_d`` gives stop probabilities (the distribution output)."""
        return self.config.output == "distribution"

    def set_feature_normalisation(self, mean: np.ndarray, std: np.ndarray) -> None:
        """Standardise node features with these ``[F]`` statistics (std floored at 1e-3)."""
        self.feature_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.feature_std.copy_(torch.as_tensor(np.maximum(std, 1e-3), dtype=torch.float32))

    def tokens(self, texts: Sequence[str]) -> Tensor:
        """Token ids ``[T, L]`` of instruction texts (UNK for unknown words; with the open
        vocabulary, words GloVe knows get ids past the vocabulary, ``perception.text``)."""
        if self.text.glove is not None:
            return encode_open_instructions(
                list(texts), self.vocab, self.text.glove, self.config.text.max_tokens
            )
        return encode_instructions(list(texts), self.vocab, self.config.text.max_tokens)

    def encode(self, token_ids: Tensor) -> Tensor | TextEncoding:
        """What the network reads of token ids ``[T, L]``: the sentence vectors ``[T, 2H]``, or
        with ``network.token_grounding`` or the transformer the whole ``TextEncoding`` (token
        states too). Callers pass it on to ``raw`` / ``distances`` unchanged."""
        encoding = self.text(token_ids)
        return encoding if self.config.network.reads_tokens else encoding.sentence

    def raw(self, batch: GraphBatch, sentence: Tensor) -> Tensor:
        """The network's output on standardised features: ``[N]`` scaled distances
        (regression) or ``[N, bins]`` logits (distribution)."""
        features = (batch.node_features - self.feature_mean) / self.feature_std
        return self.network(replace(batch, node_features=features), sentence)

    def distances(self, batch: GraphBatch, sentence: Tensor) -> Tensor:
        """Predicted distances ``[N]`` (m; regression unclamped, distribution its mean)."""
        return self.distances_and_stop(batch, sentence)[0]

    def stop_bins(self, stop_radius_m: float | None = None) -> int:
        """How many bins lie below ``stop_radius_m`` (m; default the config's), which must be
        a bin edge below the last bin; raises ``ValueError`` naming the radius otherwise."""
        if stop_radius_m is None or stop_radius_m == self.config.stop_radius_m:
            return self._stop_bins
        edges = stop_radius_m / self.config.bin_width_m
        if abs(edges - round(edges)) > 1e-6 or not 0 < round(edges) < self.config.bins:
            raise ValueError(
                f"stop radius {stop_radius_m} m is not a bin edge of this F_d's distribution "
                f"({self.config.bins} bins of {self.config.bin_width_m} m)"
            )
        return int(round(edges))

    def distances_and_stop(
        self, batch: GraphBatch, sentence: Tensor, stop_radius_m: float | None = None
    ) -> tuple[Tensor, Tensor | None]:
        """Predicted distances ``[N]`` (m) and stop probabilities ``P(d < stop_radius_m)``
        ``[N]`` (default radius the config's; None for the regression output)."""
        return self.distances_and_stop_of_raw(self.raw(batch, sentence), stop_radius_m)

    def distances_and_stop_of_raw(
        self, out: Tensor, stop_radius_m: float | None = None
    ) -> tuple[Tensor, Tensor | None]:
        """``distances_and_stop`` of the network's raw output ``out`` (``raw``)."""
        if not self.has_stop:
            return out * self.config.distance_scale_m, None
        p = torch.softmax(out, dim=-1)
        return p @ self._centres, p[:, : self.stop_bins(stop_radius_m)].sum(-1)

    def forward(self, batch: GraphBatch, token_ids: Tensor) -> Tensor:
        """Predicted distances ``[N]`` (m) for a batch whose ``graph_text`` indexes rows of
        ``token_ids`` ``[T, L]``."""
        return self.distances(batch, self.encode(token_ids))

    @torch.no_grad()
    def sentence(self, text: str) -> Tensor | TextEncoding:
        """What the network reads of one instruction (``encode``; the sentence vector
        ``[1, 2H]`` without token grounding), in eval mode."""
        with eval_mode(self):
            return self.encode(self.tokens([text]))

    @torch.no_grad()
    def predict(self, graphs: Sequence[GraphArrays], sentence: Tensor) -> list[np.ndarray]:
        """Per graph, the predicted distances ``[N_i]`` float32 (m) of its nodes, all graphs in
        one batched call with one instruction's ``sentence`` ``[1, 2H]`` (eval mode)."""
        return [d for d, _ in self.predict_with_stop(graphs, sentence)]

    @torch.no_grad()
    def predict_with_stop(
        self,
        graphs: Sequence[GraphArrays],
        sentence: Tensor,
        stop_radius_m: float | None = None,
    ) -> list[tuple[np.ndarray, np.ndarray | None]]:
        """Per graph, ``(distances [N_i], stop probabilities P(d < stop_radius_m) [N_i] or
        None)`` float32, all graphs in one batched call (eval mode). The radius (m) defaults
        to the config's; the agents pass their own stop radius."""
        if not graphs:
            return []
        with eval_mode(self):
            batch = collate_graphs(graphs)
            d, p = self.distances_and_stop(batch, sentence, stop_radius_m)
        cuts = batch.graph_offsets[1:-1].numpy()
        ds = np.split(d.numpy(), cuts)
        ps = np.split(p.numpy(), cuts) if p is not None else [None] * len(ds)
        return list(zip(ds, ps, strict=True))


def distribution_targets(labels: Tensor, config: DistanceFunctionConfig) -> Tensor:
    """``[N, bins]`` training targets of the distribution output: the mass of a Gaussian
    ``N(label, label_sigma_m)`` in each bin (the first bin open below, the last open above, so
    every row sums to 1). ``labels`` ``[N]`` metres, finite."""
    w = config.bin_width_m
    inner = torch.arange(1, config.bins, dtype=labels.dtype, device=labels.device) * w
    cdf = 0.5 * (
        1 + torch.erf((inner[None, :] - labels[:, None]) / (config.label_sigma_m * 2**0.5))
    )
    zeros = torch.zeros_like(labels)[:, None]
    ones = torch.ones_like(labels)[:, None]
    return torch.diff(torch.cat([zeros, cdf, ones], dim=1), dim=1)


def distance_function_from_card(card: dict, config: DistanceFunctionConfig) -> DistanceFunction:
    """The (untrained) ``F_d`` a checkpoint's card describes: ``config`` is its ``config`` field
    already rebuilt; ``vocabulary`` (the word list, PAD and UNK first) and ``feature_dim`` (the
    node feature width) come from the card too. GloVe is not read: the weights replace the
    embeddings. A ``ValueError`` names a missing or unusable field (``checkpoint_kinds`` adds
    the file)."""
    vocab = card_vocabulary(card)
    if "feature_dim" not in card:
        raise ValueError("the card has no field 'feature_dim'")
    try:
        feature_dim = int(card["feature_dim"])
    except (TypeError, ValueError) as error:
        raise ValueError(f"field 'feature_dim': {error}") from None
    return DistanceFunction(config, vocab, feature_dim, glove=False)


def card_vocabulary(card: dict) -> Vocabulary:
    """The instruction vocabulary on an ``F_d`` card (its ``vocabulary``, PAD and UNK first):
    the words the checkpoint reads, every other one being ``<unk>``. A ``ValueError`` names the
    field when it is missing or not a word list."""
    if "vocabulary" not in card:
        raise ValueError("the card has no field 'vocabulary'")
    words = card["vocabulary"]
    if not isinstance(words, list):
        raise ValueError(
            f"field 'vocabulary': expected a list of words, found {type(words).__name__}"
        )
    try:
        return Vocabulary(word_list=tuple(str(w) for w in words))
    except (TypeError, ValueError) as error:
        raise ValueError(f"field 'vocabulary': {error}") from None


__all__ = [
    "OUTPUTS",
    "DistanceFunction",
    "DistanceFunctionConfig",
    "card_vocabulary",
    "distance_function_from_card",
    "distribution_targets",
]
