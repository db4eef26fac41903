"""Depth units in crowds: per-unit recall of the people each sensor sees, by visibility and
by cause, and the end-to-end /where count figures.

Every sensor of a scenario's layout is rendered (simulated Kinect v1) and run through its
:class:`~where_pkg.depth.unit.DepthUnit`; the units' detections are fused with the WHERE
rule (each sensor's ``measurement``: the units report body centres). Per unit and frame, each person
the unit sees (visibility v >= 0.4: visible pixels over the pixels of their whole body alone
and without an image border, torso within range; see
:class:`~where_pkg.depth.recording.VisibilityJudge`) is

- ``detected``: the nearest detection lies within 0.35 m and is not nearer to someone else;
- ``merged``: else, some detection lies within 0.5 m of them and of someone else;
- ``off``: else, a detection within 0.5 m (their own, placed badly);
- ``unread``: else, fewer than 0.4 of their whole image has a depth reading (mostly the
  projector's shadow of the nearer body that hides the rest: nothing to detect);
- ``rejected``: else, the detector had a candidate piece within 0.5 m that failed its checks
  (height, width, surface, range);
- ``lost``: else (no piece near them: their points joined someone else's piece, or fell
  between pieces).

What hides the unseen part is ``occluded`` (more hidden behind nearer people or furniture
than cut by the border), ``border`` or ``whole`` (v >= 0.95). Distances are on the floor,
detections mapped through the calibrated poses. End to end (all units' detections per frame):
``units_find_all_seen`` the frames where every seen person has a detection within 0.5 m,
``where`` the frames where /where's count equals the people seen by some sensor,
``where_vs_reported`` equals the people with a detection within 0.5 m, ``where_under``
below that (``where_under_own``: below the people that are the nearest person of some
detection within 0.5 m, so a neighbour 0.45 m from someone's detection does not count);
``seen_unreported`` the frames where someone seen has no detection within 0.5 m,
``unseen_reported`` where someone seen by no sensor (v < 0.4) has one (both make
``units_find_all_seen`` fail).

Run: tools/env.sh python3 bench/depth_crowd.py paper_crowd.yaml [more.yaml] [--duration 20]
"""
from __future__ import annotations

import argparse
import collections
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from where_pkg.depth.recording import MIN_VISIBLE, VisibilityJudge  # noqa: E402
from where_pkg.depth.unit import DepthUnit, SimDepthCamera  # noqa: E402
from where_pkg.fusion import Fuser  # noqa: E402
from where_pkg.layout import layout_from_dict  # noqa: E402
from where_pkg.sim.body import BodyPose  # noqa: E402
from where_pkg.sim.single import World, load_named_scenario  # noqa: E402

#: Visibility bands of the recall table, (low, high) with high exclusive but the top one.
BANDS = ((0.8, 1.01), (0.6, 0.8), (MIN_VISIBLE, 0.6))
#: A detection this near (m, on the floor) and not nearer to someone else is a hit.
HIT = 0.35
#: A detection this near two people stands for both (merged); also the end-to-end gate.
NEAR = 0.5
OUTCOMES = ("detected", "merged", "off", "unread", "rejected", "lost")
HIDERS = ("whole", "occluded", "border")


def _record_pieces(unit: DepthUnit, sink: list) -> None:
    """Make the unit's detector append the floor positions (across, along) of its candidate
    pieces, before its checks, to ``sink`` each frame (a diagnostic hook)."""
    measurer = unit.detector.measurer
    measure = measurer.measure

    def recording(p, *args):
        sink.append(np.column_stack([p.total(p.a) / p.count, p.total(p.b) / p.count]))
        return measure(p, *args)

    measurer.measure = recording


def _floor_to_psn(unit: DepthUnit, ground: np.ndarray) -> np.ndarray:
    """(n, 2) psn floor xy of detector floor coordinates (across, along)."""
    if len(ground) == 0:
        return np.zeros((0, 2))
    det = unit.detector
    optical = det._points(ground[:, 0], ground[:, 1], np.zeros(len(ground)))
    return np.array([unit.geometry.to_psn(q)[:2] for q in optical])


def classify(people: np.ndarray, dets: np.ndarray, pieces: np.ndarray) -> list[str]:
    """Outcome (one of :data:`OUTCOMES`) of each person (floor xy (n, 2)) against one unit's
    detections and candidate pieces (floor xy)."""
    out = []
    if len(dets):
        d = np.hypot(*(dets[:, None, :] - people[None, :, :]).transpose(2, 0, 1))
    for i in range(len(people)):
        if len(dets):
            j = int(np.argmin(d[:, i]))
            if d[j, i] <= HIT and np.argmin(d[j]) == i:
                out.append("detected")
                continue
            near = np.flatnonzero(d[:, i] <= NEAR)
            others = np.delete(d[near], i, axis=1) if len(people) > 1 else np.zeros((len(near), 0))
            if len(near) and (others <= NEAR).any():
                out.append("merged")
                continue
            if len(near):
                out.append("off")
                continue
        if len(pieces) and np.min(np.hypot(*(pieces - people[i]).T)) <= NEAR:
            out.append("rejected")
        else:
            out.append("lost")
    return out


def run(name: str, duration: float, size: tuple[int, int]) -> dict:
    """Diagnose one scenario; tallies per (sensor, band, hider, outcome) and end to end."""
    sc = load_named_scenario(name).with_overrides(duration=duration)
    lay = sc.layout
    d = lay.to_dict()
    d["fusion"] = {**d["fusion"], "method": "where"}
    d["fusion"].setdefault("where", {})
    for body in d["sensors"].values():
        body["measurement"] = {"point": "centre"}
    fuser = Fuser(layout_from_dict(d))
    cams = [(s, SimDepthCamera(sc, s, lay, size)) for s in lay.sensor_ids]
    units = {s: DepthUnit(s, lay.geometry(s), c.intrinsics) for s, c in cams}
    pieces = {s: [] for s in units}
    for s, c in cams:
        units[s].learn_background([c.render([]) for _ in range(10)])
        _record_pieces(units[s], pieces[s])
    judge = VisibilityJudge(sc, cams)
    tally: collections.Counter = collections.Counter()
    errors: dict = {b: [] for b in BANDS}
    ends: collections.Counter = collections.Counter()
    world, n, detect_s = World(sc), 0, 0.0
    for k in range(sc.n_frames):
        f = world.step()
        bodies = [BodyPose.from_joints(j) for j in f.joints]
        people = np.asarray(f.torso)[:, :2]
        seen_any = np.zeros(len(bodies), dtype=bool)
        all_dets = []
        for (s, cam), canvas in zip(cams, judge.canvases):
            unit, geo = units[s], cam.geometry
            depth = cam.render(bodies)
            t0 = time.process_time()
            pieces[s].clear()
            dets = unit.process(depth, k / sc.rate)
            detect_s += time.process_time() - t0
            all_dets += dets
            _, label = cam.renderer.ideal(bodies)
            visible = np.bincount(label[label >= 0].ravel(), minlength=len(bodies))
            dxy = np.array([unit.geometry.to_psn(np.array(x.position))[:2]
                            for x in dets]).reshape(-1, 2)
            cand = _floor_to_psn(unit, pieces[s][0]) if pieces[s] else np.zeros((0, 2))
            outcome = classify(people, dxy, cand)
            read = np.bincount(label[(label >= 0) & (depth > 0)].ravel(), minlength=len(bodies))
            for i, body in enumerate(bodies):
                z = geo.to_optical(body.joint("torso"))[2]
                if not geo.depth_range[0] <= z <= geo.depth_range[1]:
                    continue
                whole = int(np.count_nonzero(canvas.ideal([body])[1] == 0))
                if not whole or visible[i] < MIN_VISIBLE * whole:
                    continue
                seen_any[i] = True
                v = visible[i] / whole
                alone = int(np.count_nonzero(cam.renderer.ideal([body])[1] == 0))
                border, occluded = 1.0 - alone / whole, 1.0 - visible[i] / max(alone, 1)
                hider = "whole" if v >= 0.95 else ("occluded" if occluded >= border
                                                   else "border")
                band = next(b for b in BANDS if b[0] <= v < b[1])
                what = outcome[i]
                if what in ("rejected", "lost") and read[i] < MIN_VISIBLE * whole:
                    what = "unread"
                tally[(s, band, hider, what)] += 1
                if what == "detected":
                    errors[band].append(float(np.min(np.hypot(*(dxy - people[i]).T))))
        n += 1
        pts = np.array([lay.geometry(x.sensor).to_psn(np.array(x.position))[:2]
                        for x in all_dets]).reshape(-1, 2)
        truth = int(seen_any.sum())
        near = np.array([len(pts) > 0 and np.min(np.hypot(*(pts - t).T)) < NEAR
                         for t in people], dtype=bool)
        reported = int(near.sum())
        # People some detection within NEAR is nearest to (its own, not a neighbour's).
        own = set()
        if len(pts):
            gap = np.hypot(*(pts[:, None, :] - people[None, :, :]).transpose(2, 0, 1))
            own = {int(j) for d_, j in zip(gap, np.argmin(gap, axis=1)) if d_[j] < NEAR}
        count = len(fuser.fuse(all_dets))
        ends["units_find_all_seen"] += reported == truth
        ends["where"] += count == truth
        ends["where_vs_reported"] += count == reported
        ends["where_under"] += count < reported
        ends["where_under_own"] += count < len(own)
        ends["where_over"] += count > reported
        ends["seen_unreported"] += bool((seen_any & ~near).any())
        ends["unseen_reported"] += bool((near & ~seen_any).any())
        ends["fp_dets"] += sum(1 for p in pts if np.min(np.hypot(*(people - p).T)) >= NEAR)
        ends["dets"] += len(pts)
    ends = {m: v / n for m, v in ends.items()}
    ends["detect_ms"] = 1e3 * detect_s / (n * len(cams))
    return {"tally": tally, "ends": ends, "errors": errors, "frames": n, "sensors": list(units)}


def _recall(tally: collections.Counter, keep) -> tuple[float, int]:
    hit = sum(v for key, v in tally.items() if keep(key) and key[3] == "detected")
    total = sum(v for key, v in tally.items() if keep(key))
    return (hit / total if total else float("nan")), total


def report(name: str, r: dict) -> None:
    """Print one scenario's tables (Markdown)."""
    t = r["tally"]
    print(f"## {name}: {r['frames']} frames, sensors {', '.join(r['sensors'])}\n")
    print("| unit | " + " | ".join(f"v {lo:.1f}-{min(hi, 1.0):.1f}" for lo, hi in BANDS)
          + " | all |")
    print("|---" * (len(BANDS) + 2) + "|")
    for s in r["sensors"] + ["all"]:
        cells = []
        for band in list(BANDS) + [None]:
            rec, total = _recall(t, lambda k, s=s, band=band: (s == "all" or k[0] == s)
                                 and (band is None or k[1] == band))
            cells.append(f"{rec:.3f} ({total})")
        print(f"| {s} | " + " | ".join(cells) + " |")
    print("\nOutcomes, all units (share of the seen people in each row):\n")
    print("| band | hidden by | n | " + " | ".join(OUTCOMES) + " |")
    print("|---" * (len(OUTCOMES) + 3) + "|")
    for band in BANDS:
        for hider in HIDERS:
            row = {o: sum(v for k, v in t.items() if k[1] == band and k[2] == hider
                          and k[3] == o) for o in OUTCOMES}
            total = sum(row.values())
            if total:
                print(f"| {band[0]:.1f}-{min(band[1], 1.0):.1f} | {hider} | {total} | "
                      + " | ".join(f"{row[o] / total:.3f}" for o in OUTCOMES) + " |")
    print("\nEnd to end:", {m: round(v, 4) for m, v in r["ends"].items()}, "\n", flush=True)
    errors = r["errors"]
    print("Floor error (m) of detected people, median / p90 by band:",
          {f"{b[0]:.1f}": (round(float(np.median(errors[b])), 3),
                           round(float(np.percentile(errors[b], 90)), 3))
           for b in BANDS if errors[b]}, "\n", flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0].replace("\n", " "),
        epilog="Outcomes: " + ", ".join(OUTCOMES) + " (see the module docstring).")
    parser.add_argument("scenarios", nargs="+", help="scenario files (config/scenarios/...)")
    parser.add_argument("--duration", type=float, default=20.0, help="seconds of each")
    parser.add_argument("--size", type=int, nargs=2, default=(320, 240),
                        metavar=("W", "H"), help="capture resolution of every unit")
    args = parser.parse_args(argv)
    if args.duration <= 0:
        parser.error("need --duration > 0")
    for name in args.scenarios:
        report(name, run(name, args.duration, tuple(args.size)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
