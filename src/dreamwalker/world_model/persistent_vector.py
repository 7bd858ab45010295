"""An immutable sequence with cheap updated copies (a trie of 16-wide tuples).

``PersistentVector.updated({index: value})`` returns a new vector sharing every untouched tuple
with the old one: an update copies only the O(log16 N) tuples on the paths to the changed or
appended slots. The environment graph keeps its nodes, adjacency lists, edges and spatial hash
in these, so the planner can branch a graph thousands of times per decision.
"""

from __future__ import annotations

_BITS = 4
_WIDTH = 1 << _BITS
_MASK = _WIDTH - 1


def _assoc(node: tuple, shift: int, items: list[tuple[int, object]]) -> tuple:
    """A copy of trie ``node`` (at level ``shift``) with ``items`` [(index, value), ...] set.

    ``items`` is sorted by index, all inside this node's range; indices past the node's end
    must continue it without gaps, so new slots are appended in order."""
    children = list(node)
    if shift == 0:
        for index, value in items:
            slot = index & _MASK
            if slot < len(children):
                children[slot] = value
            else:
                children.append(value)
        return tuple(children)
    start, count = 0, len(items)
    while start < count:
        slot = (items[start][0] >> shift) & _MASK
        end = start + 1
        while end < count and (items[end][0] >> shift) & _MASK == slot:
            end += 1
        if slot < len(children):
            children[slot] = _assoc(children[slot], shift - _BITS, items[start:end])
        else:
            children.append(_assoc((), shift - _BITS, items[start:end]))
        start = end
    return tuple(children)


def _flatten(node: tuple, shift: int, out: list) -> None:
    if shift == 0:
        out.extend(node)
    else:
        for child in node:
            _flatten(child, shift - _BITS, out)


class PersistentVector:
    """An immutable sequence whose ``updated`` copy shares all untouched storage with it."""

    __slots__ = ("_size", "_shift", "_root")

    def __init__(self, size: int = 0, shift: int = 0, root: tuple = ()) -> None:
        self._size = size
        self._shift = shift
        self._root = root

    def __len__(self) -> int:
        return self._size

    def __getitem__(self, index: int):
        if not 0 <= index < self._size:
            raise IndexError(index)
        node, shift = self._root, self._shift
        while shift:
            node = node[(index >> shift) & _MASK]
            shift -= _BITS
        return node[index & _MASK]

    def updated(self, changes: dict[int, object]) -> PersistentVector:
        """A new vector with ``changes`` {index: value} applied; indices from ``len(self)`` on
        append and must be contiguous."""
        if not changes:
            return self
        items = sorted(changes.items())
        size = self._size
        appended = [i for i, _ in items if i >= size]
        if appended and appended != list(range(size, size + len(appended))):
            raise IndexError("appended indices must continue the vector without gaps")
        if items[0][0] < 0:
            raise IndexError(items[0][0])
        new_size = size + len(appended)
        root, shift = self._root, self._shift
        while new_size > 1 << (shift + _BITS):
            root, shift = (root,), shift + _BITS
        return PersistentVector(new_size, shift, _assoc(root, shift, items))

    def to_list(self) -> list:
        out: list = []
        _flatten(self._root, self._shift, out)
        return out

    def __reduce__(self):
        return (PersistentVector, (self._size, self._shift, self._root))


__all__ = ["PersistentVector"]
