"""Settled visibility per node, kept by a prepared map across its searches.

A configuration space never changes, so what a search learns about a segment between two corners stays
true: a segment found blocked among some entities is blocked in every search that includes them (and
one that crosses an edge of entity e in every search that includes e), and one found clear among some
entities is clear in every search over fewer. Searches over subsets of the entities (the ESOVG rounds)
reuse exactly those facts and test the rest. Start and goal are never kept (each query has its own).
A kept status is the one the test would give again, so the memo never changes a result.

A corner that a second search over the same entity subset reaches is worth knowing fully: that search
tests all its candidates at once and keeps the visible ones (``Neighbours``), and every later search
takes that short list instead of filtering every corner of the map.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planner.visibility import BLOCKED, UNKNOWN, VISIBLE

Test = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
Row = tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray
]  # corner positions (sorted), statuses, subsets, blockers

MAX_CELLS = 20_000_000  # kept statuses over all rows (11 bytes each), so a huge map stays bounded
MAX_MASKS = 64  # distinct entity subsets remembered (each search compares its own with all of them)
MAX_NEIGHBOURS = 4_000_000  # corners noted and neighbours kept, over all subsets (16 bytes a neighbour)


@dataclass(frozen=True, slots=True)
class Neighbours:
    """Every visible corner a search may go on to from one corner, in searches over one entity subset:
    the corners whose segment from it is tangent at both ends and clear (indices into that search's
    nodes, ascending), and the segment lengths."""

    ids: np.ndarray
    length: np.ndarray


class VisibilityMemo:
    """One row per settled corner: for each segment to a corner that searches tested, the corner (its
    position in ``nodes``; the row is sorted by it), the status, the entity subset of the search that
    found it and, if blocked by crossing an edge, that edge's entity. Rows hold only what was tested,
    so a search that tests a few segments from each of many corners writes little."""

    def __init__(self, nodes: np.ndarray) -> None:
        self._nodes = nodes  # sorted keys of every corner of the scene (vertex ids, or arc keys)
        self._kept: dict[int, Row] = {}
        self._cells = 0
        # what the current search found (corner, subset id, ends, statuses, blockers, as tested), merged
        # into the rows when the next one starts: a search never asks again about a segment it tested, so
        # its own answers only serve later searches (and a one-shot plan never pays for keeping them)
        self._pending: list[tuple[int, int, np.ndarray, np.ndarray, np.ndarray]] = []
        self._masks: list[np.ndarray] = []
        self._mask_ids: dict[bytes, int] = {}
        self._neighbours: dict[tuple[int, int], Neighbours | None] = {}  # None: reached once, not learned
        self._neighbour_entries = 0

    def __getstate__(self) -> np.ndarray:
        """What the memo has learned is no part of the map's value: it pickles (and copies) empty."""
        return self._nodes

    def __setstate__(self, nodes: np.ndarray) -> None:
        self.__init__(nodes)

    @property
    def _rows(self) -> dict[int, Row]:
        """Every row, with what the last search found merged in."""
        self._merge()
        return self._kept

    def _merge(self) -> None:
        """Merge what the last search found into the rows (while they stay within MAX_CELLS)."""
        for v, mask_id, ends, status, blocker in self._pending:
            keep = (ends >= 0) & ((status == VISIBLE) | (status == BLOCKED))
            if not keep.any():
                continue
            idx = np.searchsorted(self._nodes, ends[keep]).astype(np.int32)
            masks = np.full(len(idx), mask_id, dtype=np.int16)
            new: Row = (idx, status[keep].astype(np.int8), masks, blocker[keep].astype(np.int32))
            row = self._kept.get(v)
            before = 0 if row is None else len(row[0])
            if self._cells + len(new[0]) > MAX_CELLS:
                break
            if row is not None:
                new = tuple(np.concatenate([old, part]) for old, part in zip(row, new, strict=True))
            order = np.argsort(new[0], kind="stable")
            ordered = new[0][order]
            last = order[np.append(ordered[1:] != ordered[:-1], True)]  # a later answer replaces an earlier
            self._kept[v] = (new[0][last], new[1][last], new[2][last], new[3][last])
            self._cells += len(last) - before
        self._pending.clear()

    def view(self, entity_mask: np.ndarray) -> MemoView:
        """The memo as one search over ``entity_mask`` may use it (the last search's answers merged in)."""
        self._merge()
        key = entity_mask.tobytes()
        if key not in self._mask_ids and len(self._masks) < MAX_MASKS:
            self._mask_ids[key] = len(self._masks)
            self._masks.append(entity_mask.copy())
        known = np.array(self._masks) if self._masks else np.zeros((0, len(entity_mask)), dtype=bool)
        fewer = ~(entity_mask & ~known).any(axis=1)  # this search's entities are among the stored ones
        more = ~(known & ~entity_mask).any(axis=1)  # the stored ones are among this search's
        return MemoView(self, self._mask_ids.get(key, -1), entity_mask, fewer, more)


class MemoView:
    """Look-ups and additions of one search."""

    def __init__(
        self, memo: VisibilityMemo, mask_id: int, mask: np.ndarray, fewer: np.ndarray, more: np.ndarray
    ):
        self._memo = memo
        self._id = mask_id
        self._mask = mask
        self._fewer = fewer
        self._more = more

    @property
    def keeping(self) -> bool:
        """Whether what this search finds is kept (``store`` does nothing otherwise)."""
        return self._id >= 0

    def knows(self, v: int) -> bool:
        """Whether any segment from corner ``v`` is kept (if not, ``lookup`` finds every one UNKNOWN)."""
        return v in self._memo._kept

    def knows_rows(self, rows: np.ndarray) -> np.ndarray:
        """``knows`` for each of ``rows``."""
        kept = self._memo._kept
        if not kept:
            return np.zeros(len(rows), dtype=bool)
        return np.isin(rows, np.fromiter(kept, dtype=np.intp, count=len(kept)))

    def lookup(self, v: int, ends: np.ndarray) -> np.ndarray:
        """VISIBLE, BLOCKED or UNKNOWN for the segments from corner ``v`` to corners ``ends`` (vertex
        ids, -1 for the goal)."""
        out = np.full(len(ends), UNKNOWN, dtype=np.int8)
        row = self._memo._kept.get(v)
        if row is None:
            return out
        kept, status, mask_id, blocker = row
        known = ends >= 0
        idx = np.searchsorted(self._memo._nodes, ends[known])
        at = np.minimum(np.searchsorted(kept, idx), len(kept) - 1)
        st, mid, by = status[at], mask_id[at], blocker[at]
        stored = kept[at] == idx
        safe = np.maximum(mid, 0)
        visible = (st == VISIBLE) & stored & self._fewer[safe]
        blocked = (st == BLOCKED) & stored & (self._more[safe] | ((by >= 0) & self._mask[np.maximum(by, 0)]))
        part = np.full(len(idx), UNKNOWN, dtype=np.int8)
        part[visible] = VISIBLE
        part[blocked] = BLOCKED
        out[known] = part
        return out

    def neighbours(self, v: int) -> Neighbours | None:
        """The visible neighbours kept for corner ``v`` in searches over this entity subset, if any."""
        return self._memo._neighbours.get((self._id, v))

    def reached_before(self, v: int) -> bool:
        """Whether a search over this entity subset reached corner ``v`` before (and note that one has
        now), so a search can learn all of a corner's neighbours once it is met again."""
        memo = self._memo
        if v < 0 or self._id < 0 or memo._neighbour_entries >= MAX_NEIGHBOURS:
            return False
        key = (self._id, v)
        if key in memo._neighbours:
            return True
        memo._neighbours[key] = None
        memo._neighbour_entries += 1
        return False

    def keep_neighbours(self, v: int, row: Neighbours) -> None:
        """Keep corner ``v``'s visible neighbours while the memo has room (each corner noted counts as
        one entry, and its neighbours one each); once one does not fit, the memo notes no more."""
        memo = self._memo
        key = (self._id, v)
        grow = len(row.ids) + (key not in memo._neighbours)
        if v < 0 or self._id < 0:
            return
        if memo._neighbour_entries + grow > MAX_NEIGHBOURS:
            memo._neighbour_entries = MAX_NEIGHBOURS
            return
        memo._neighbours[key] = row
        memo._neighbour_entries += grow

    def store(self, v: int, ends: np.ndarray, status: np.ndarray, blocker: np.ndarray) -> None:
        """Keep the VISIBLE and BLOCKED answers of this search (``blocker`` -1 where not known)."""
        if v >= 0 and self._id >= 0:
            self._memo._pending.append((v, self._id, ends, status.copy(), blocker))


def answer(memo: MemoView | None, row: int, ends: np.ndarray, test: Test) -> np.ndarray:
    """The statuses of the segments from ``row`` to ``ends``: what ``memo`` knows, and for the rest
    ``test(selection)``, which returns their statuses and blockers (then kept). Row -1 is never kept."""
    if memo is None or row < 0:
        return test(np.arange(len(ends)))[0]
    if not memo.knows(row):
        found, blocker = test(np.arange(len(ends)))
        memo.store(row, ends, found, blocker)
        return found
    status = memo.lookup(row, ends)
    todo = np.flatnonzero(status == UNKNOWN)
    if len(todo):
        found, blocker = test(todo)
        status[todo] = found
        memo.store(row, ends[todo], found, blocker)
    return status
