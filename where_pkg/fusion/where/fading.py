"""What the offsets and the error model share: pairs queued frame by frame, folded into
fading sums only when they are solved anew (so a frame costs next to nothing)."""
from __future__ import annotations

import numpy as np


def add_at(target: np.ndarray, index, values) -> None:
    """``np.add.at(target, index, values)`` by bincounts over the flat indices: the same
    sums, several times faster on the thousands of entries a fold adds. ``index``: an int
    array into the first axis, or a tuple of them into the first axes; ``target``
    contiguous."""
    index = np.broadcast_arrays(*(index if isinstance(index, tuple) else (index,)))
    lead, inner = target.shape[:len(index)], target.shape[len(index):]
    flat = np.ravel_multi_index(tuple(index), lead).ravel()
    values = np.broadcast_to(values, index[0].shape + inner).reshape(len(flat), -1)
    size = int(np.prod(lead))
    rows = target.reshape(size, -1)
    for column in range(values.shape[1]):
        rows[:, column] += np.bincount(flat, values[:, column], minlength=size)


class FadingPairs:
    """Per-frame batches of pairs, faded over ``window`` frames, solved in each of the
    first RESOLVE_FIRST frames (a unit's bias or noise beyond its prior splits people from
    the first frame, and the second can use what the first taught), every RESOLVE_EARLY
    during the first WARM_UP (while the first estimates build up), then every
    RESOLVE_EVERY. A subclass folds the pending pairs in (``_fold``) and solves
    (``_solve``) at ``settle``: the caller chooses when, so that a live fusion can do it
    after its output is out."""

    RESOLVE_EVERY = 30
    RESOLVE_EARLY = 5
    RESOLVE_FIRST = 3
    WARM_UP = 300

    def __init__(self, window: int):
        self.fade = 1.0 - 1.0 / window
        self.frames = self.folded = 0
        self.pending: list[tuple] = []
        #: A solution is due (``queue`` said so) and ``settle`` has not made it yet.
        self.due = False

    def queue(self, *arrays: np.ndarray) -> None:
        """Keep one frame's pairs (arrays of one length each, per pair); ``due`` once it is
        time to fold and solve."""
        if len(arrays[0]):
            self.pending.append((self.frames, *arrays))
        self.frames += 1
        every = self.RESOLVE_EVERY if self.frames > self.WARM_UP else self.RESOLVE_EARLY
        if self.frames <= self.RESOLVE_FIRST or self.frames % every == 0:
            self.due = True

    def settle(self) -> bool:
        """Fold in the pending pairs and solve, if a solution is due; True if it was."""
        if not self.due:
            return False
        self.due = False
        self._fold()
        self._solve()
        return True

    def _fold(self) -> None:
        raise NotImplementedError

    def _solve(self) -> None:
        raise NotImplementedError

    def take(self) -> tuple[float, tuple[np.ndarray, ...] | None]:
        """(how much the sums fade since the last fold, the pending pairs concatenated with
        the frame each came from first; None when there are none), emptying the queue."""
        fade = self.fade ** (self.frames - self.folded)
        self.folded = self.frames
        if not self.pending:
            return fade, None
        batch = tuple(np.concatenate(v) for v in zip(*[
            (np.full(len(x[1]), x[0]), *x[1:]) for x in self.pending]))
        self.pending.clear()
        return fade, batch

    def age(self, frame: np.ndarray) -> np.ndarray:
        """Each pair's weight for how many frames ago it came."""
        return self.fade ** (self.frames - frame)
