"""Cards carry the SHA-256 of their weights: written by ``save_checkpoint``, present on every
shipped card, checked by ``check_weights_digest``, added to older cards by
``add_weights_digest`` without touching anything else in them."""

from __future__ import annotations

import hashlib
import json
import shutil
import warnings

import pytest
from torch import nn

from dreamwalker.checkpoint_io import (
    DIGEST_FIELD,
    SHIPPED_DIR,
    card_path,
    check_weights_digest,
    read_card,
)
from dreamwalker.errors import CheckpointError, UnverifiedCheckpointWarning
from dreamwalker.training.checkpoint import add_weights_digest, save_checkpoint


def _sha256(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def copy_shipped(name: str, folder):
    """A copy of the shipped checkpoint ``name`` (weights and card) in ``folder``."""
    weights = folder / f"{name}.safetensors"
    shutil.copy(SHIPPED_DIR / f"{name}.safetensors", weights)
    shutil.copy(SHIPPED_DIR / f"{name}.json", card_path(weights))
    return weights


def zero_tail(path, count: int = 200) -> None:
    """Overwrite the last ``count`` bytes of ``path`` with zeros, in place."""
    data = bytearray(path.read_bytes())
    data[-count:] = bytes(count)
    path.write_bytes(bytes(data))


def test_every_shipped_card_records_the_digest_of_its_weights():
    cards = sorted(SHIPPED_DIR.glob("*.json"))
    assert len(cards) >= 10
    for card in cards:
        recorded = json.loads(card.read_text())[DIGEST_FIELD]
        assert recorded == _sha256(card.with_suffix(".safetensors")), card.name


def test_save_checkpoint_writes_the_digest_of_the_file_it_wrote(tmp_path):
    weights = save_checkpoint(
        tmp_path / "m.safetensors", nn.Linear(3, 2), {"kind": "k", DIGEST_FIELD: "stale"}
    )
    card = json.loads(card_path(weights).read_text())
    assert card[DIGEST_FIELD] == _sha256(weights)
    assert check_weights_digest(weights, card) == card[DIGEST_FIELD]


def test_weights_changed_after_saving_are_one_line_naming_the_file(tmp_path):
    weights = copy_shipped("distance_test", tmp_path)
    card = read_card(weights, "distance_function")
    assert check_weights_digest(weights, card) == card[DIGEST_FIELD]
    zero_tail(weights)
    with pytest.raises(CheckpointError) as error:
        check_weights_digest(weights, card)
    message = str(error.value)
    assert "\n" not in message
    assert message.startswith(f"{weights}: the weights do not match their card distance_test.json")


def test_a_card_without_a_digest_loads_with_a_warning_and_gets_one_added(tmp_path):
    weights = copy_shipped("waypoints_test", tmp_path)
    shipped_text = card_path(weights).read_text()
    card = json.loads(shipped_text)
    del card[DIGEST_FIELD]
    old_text = json.dumps(card, indent=2, sort_keys=True) + "\n"
    card_path(weights).write_text(old_text)
    with pytest.warns(UnverifiedCheckpointWarning, match="records no weights_sha256"):
        assert check_weights_digest(weights, card) == _sha256(weights)
    assert add_weights_digest(weights) == _sha256(weights)
    assert card_path(weights).read_text() == shipped_text  # the field, and nothing else
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_weights_digest(weights, read_card(weights, "waypoint_predictor"))


def test_add_weights_digest_never_overwrites_a_digest_that_differs(tmp_path):
    weights = copy_shipped("segmenter_test", tmp_path)
    before = card_path(weights).read_text()
    assert add_weights_digest(weights) == _sha256(weights)  # already there: left alone
    zero_tail(weights)
    with pytest.raises(CheckpointError, match="do not match their card"):
        add_weights_digest(weights)
    assert card_path(weights).read_text() == before
