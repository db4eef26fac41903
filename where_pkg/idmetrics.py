"""Identity metrics of a tracker against ground truth: IDF1 (Ristani et al. 2016) and
CLEAR-MOT ID switches (Bernardin and Stiefelhagen 2008)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Hashable, Iterable, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment


@dataclass(frozen=True)
class IdMetrics:
    """Identity figures of a run.

    Attributes
    ----------
    idtp : frames of true people covered by the track the optimal one-to-one id-to-track
        assignment gives them.
    idfn : true-person frames not so covered.
    idfp : track frames not so covering their assigned person.
    switches : CLEAR-MOT ID switches: a true person matched to a track other than the one
        they were last matched to.
    """

    idtp: int
    idfp: int
    idfn: int
    switches: int

    @property
    def idf1(self) -> float:
        """``2 IDTP / (2 IDTP + IDFP + IDFN)``; 1 for a run with nobody and no tracks."""
        total = 2 * self.idtp + self.idfp + self.idfn
        return 1.0 if total == 0 else 2.0 * self.idtp / total


def id_metrics(truth_ids_per_frame: Sequence[Iterable[Hashable]],
               track_names_per_frame: Sequence[Iterable[Hashable]],
               matches: Sequence[Iterable[tuple[Hashable, Hashable]]]) -> IdMetrics:
    """IDF1 parts and ID switches of a run.

    Parameters
    ----------
    truth_ids_per_frame : per frame, the true people present (who should be tracked).
    track_names_per_frame : per frame, the names the tracker gave out.
    matches : per frame, the (truth id, track name) pairs that are the same person in that
        frame (from detection provenance or a distance matching), one-to-one.

    Returns
    -------
    IdMetrics. A (truth, track) pair counts as an identity true positive in the frames where
    it is matched; the truth-to-track assignment is the one-to-one mapping maximising those
    counts over the whole run (linear_sum_assignment).
    """
    if not len(truth_ids_per_frame) == len(track_names_per_frame) == len(matches):
        raise ValueError(f"id_metrics: frame counts differ: {len(truth_ids_per_frame)} truth, "
                         f"{len(track_names_per_frame)} track, {len(matches)} match frames")
    n_truth = sum(len(set(ids)) for ids in truth_ids_per_frame)
    n_track = sum(len(set(names)) for names in track_names_per_frame)
    counts: dict[tuple[Hashable, Hashable], int] = {}
    last: dict[Hashable, Hashable] = {}
    switches = 0
    for k, (truth, names, pairs) in enumerate(zip(truth_ids_per_frame, track_names_per_frame,
                                                  matches)):
        truth, names, pairs = set(truth), set(names), list(pairs)
        ids_seen, names_seen = set(), set()
        for tid, name in pairs:
            if tid not in truth or name not in names:
                raise ValueError(f"id_metrics: frame {k}: match ({tid!r}, {name!r}) names a "
                                 f"person or track not in that frame")
            if tid in ids_seen or name in names_seen:
                raise ValueError(f"id_metrics: frame {k}: match ({tid!r}, {name!r}) is not "
                                 f"one-to-one")
            ids_seen.add(tid)
            names_seen.add(name)
            counts[tid, name] = counts.get((tid, name), 0) + 1
            if tid in last and last[tid] != name:
                switches += 1
            last[tid] = name
    idtp = 0
    if counts:
        tids = sorted({t for t, _ in counts}, key=repr)
        names = sorted({n for _, n in counts}, key=repr)
        ti = {t: i for i, t in enumerate(tids)}
        ni = {n: j for j, n in enumerate(names)}
        table = np.zeros((len(tids), len(names)))
        for (t, n), c in counts.items():
            table[ti[t], ni[n]] = c
        rows, cols = linear_sum_assignment(table, maximize=True)
        idtp = int(table[rows, cols].sum())
    return IdMetrics(idtp=idtp, idfp=n_track - idtp, idfn=n_truth - idtp, switches=switches)
