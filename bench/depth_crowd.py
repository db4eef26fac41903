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
``where_60`` the frames where it equals the people at least 60 % visible to some unit
(issue 17's truth), ``where_60_40`` where it lies between those and the people seen (people
40-60 % visible may be counted or not), ``where_right`` where /where's people and the
people match one to one within 0.5 m, every person at least 60 % visible to some unit has
a match, and every fused person matches someone some unit has a glimpse of (any pixel
visible, torso in range: people cut by an image border, or mostly hidden, may be counted or
not; see :func:`counted_right`), ``where_error_m`` the median floor distance of a
fused person to the person at least 60 % visible matched to them (one to one, within 0.5 m);
``seen_unreported`` the frames where someone seen has no detection within 0.5 m,
``unseen_reported`` where someone seen by no sensor (v < 0.4) has one (both make
``units_find_all_seen`` fail).

People side by side (issue 17): per unit and frame, every two people whose torsos stand
0.35-0.9 m apart on the floor and who are both at least 60 % visible to that unit is a
*pair*; the pair is *kept apart* when both have a detection of their own within 0.35 m
(detections and people matched one to one). A person is *reported twice* when they have
a detection of their own and are also the nearest person, within 0.5 m, of a detection
matched to no one.
``--spacing`` reruns each scenario with its walkers' ``min_spacing`` set to each value
(and ``--people`` with that many walkers), for a table of pairs kept apart by distance.

Run: tools/env.sh python3 bench/depth_crowd.py paper_crowd.yaml [more.yaml] [--duration 20]
     tools/env.sh python3 bench/depth_crowd.py paper_crowd.yaml --spacing 0.35 0.45 0.6 \\
         --people 12 --duration 10
"""
from __future__ import annotations

import argparse
import collections
import os
import sys
import time

import numpy as np
from scipy.optimize import linear_sum_assignment

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from where_pkg.depth.recording import MIN_VISIBLE, VisibilityJudge  # noqa: E402
from where_pkg.depth.unit import DepthUnit, SimDepthCamera  # noqa: E402
from where_pkg.fusion import Fuser  # noqa: E402
from where_pkg.layout import layout_from_dict  # noqa: E402
from where_pkg.sim import scenario_from_dict  # noqa: E402
from where_pkg.sim.body import BodyPose  # noqa: E402
from where_pkg.sim.single import World, load_named_scenario  # noqa: E402

#: Visibility bands of the recall table, (low, high) with high exclusive but the top one.
BANDS = ((0.8, 1.01), (0.6, 0.8), (MIN_VISIBLE, 0.6))
#: A detection this near (m, on the floor) and not nearer to someone else is a hit.
HIT = 0.35
#: A detection this near two people stands for both (merged); also the end-to-end gate.
NEAR = 0.5
OUTCOMES = ("detected", "merged", "off", "unread", "rejected", "lost")
#: Least share of a person's whole image visible for the side-by-side pairs (issue 17).
PAIR_VISIBLE = 0.6
#: Floor distance bands (m, low inclusive) of the side-by-side pairs.
PAIR_BANDS = ((0.35, 0.45), (0.45, 0.6), (0.6, 0.9))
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
    floor = unit.detector.floor
    return np.array([unit.geometry.to_psn(floor.point(a, b, 0.0))[:2] for a, b in ground])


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


def matching(people: np.ndarray, dets: np.ndarray) -> np.ndarray:
    """(m,) the person each detection (floor xy) stands for, -1 for none: detections and
    people (floor xy) matched one to one (least total distance), no farther than :data:`HIT`.

    Unlike :func:`classify`'s nearest rule, a detection 0.25 m from its person and 0.2 m
    from a third one still counts for its person, as in MOTA's matching."""
    owner = np.full(len(dets), -1)
    if len(dets) and len(people):
        d = np.hypot(*(dets[:, None, :] - people[None, :, :]).transpose(2, 0, 1))
        rows, cols = linear_sum_assignment(np.where(d <= HIT, d, 1e6))
        good = d[rows, cols] <= HIT
        owner[rows[good]] = cols[good]
    return owner


def twice_reported(people: np.ndarray, dets: np.ndarray, owner: np.ndarray) -> int:
    """People (floor xy) with a detection of their own (``owner`` from :func:`matching`)
    who are also the nearest person, within :data:`NEAR`, of a detection matched to no one:
    one unit reporting them twice."""
    spare = np.flatnonzero(owner < 0)
    if len(spare) == 0 or len(people) == 0:
        return 0
    d = np.hypot(*(dets[spare, None, :] - people[None, :, :]).transpose(2, 0, 1))
    nearest = np.argmin(d, axis=1)
    twice = set(nearest[d[np.arange(len(spare)), nearest] <= NEAR].tolist())
    return len(twice & set(owner[owner >= 0].tolist()))


def side_by_side(people: np.ndarray, visible: np.ndarray, outcome: list[str],
                 own: np.ndarray, tally: collections.Counter) -> None:
    """Count the unit's pairs (both at least :data:`PAIR_VISIBLE` visible, torsos within a
    :data:`PAIR_BANDS` band apart) into ``tally[(band, "pairs")]``, those it keeps apart
    (both have a detection of their own, ``own``) into
    ``tally[(band, "apart")]``, and the :func:`classify` outcomes of the members missed in
    the others into ``tally[(band, outcome)]``."""
    seen = np.flatnonzero(visible >= PAIR_VISIBLE)
    for x, i in enumerate(seen):
        for j in seen[x + 1:]:
            gap = float(np.hypot(*(people[i] - people[j])))
            band = next((b for b in PAIR_BANDS if b[0] <= gap < b[1]), None)
            if band is None:
                continue
            tally[(band, "pairs")] += 1
            tally[(band, "apart")] += bool(own[i] and own[j])
            for k in (i, j):
                if not own[k]:
                    tally[(band, outcome[k])] += 1


def counted_right(fused: np.ndarray, people: np.ndarray, must: np.ndarray,
                  may: np.ndarray) -> bool:
    """Whether the fused people (floor xy) are right: matched one to one to the people
    (least total distance, no farther than :data:`NEAR`), every person in ``must`` has one,
    and every fused person stands for someone in ``may`` (the rest are false or
    duplicates). People in ``may`` and not ``must`` may be counted or not."""
    if len(fused) == 0 or len(people) == 0:
        return not must.any() and len(fused) == 0
    d = np.hypot(*(fused[:, None, :] - people[None, :, :]).transpose(2, 0, 1))
    d[:, ~(must | may)] = np.inf
    rows, cols = linear_sum_assignment(np.where(d <= NEAR, d, 1e6))
    ok = d[rows, cols] <= NEAR
    return bool(ok.sum() == len(fused) and must[cols[ok]].sum() == must.sum())


def scenario_with(name: str, duration: float, spacing: float | None = None,
                  people: int | None = None):
    """The scenario ``name`` lasting ``duration`` s, its walkers' ``min_spacing`` and
    number replaced when given."""
    sc = load_named_scenario(name)
    if spacing is not None or people is not None:
        data = dict(sc.data)
        if spacing is not None:
            data["min_spacing"] = spacing
        if people is not None:
            data["people"] = people
        sc = scenario_from_dict(data, f"{sc.source} (min_spacing {spacing}, people {people})",
                                sc.base_dir)
    return sc.with_overrides(duration=duration)


def run(sc, size: tuple[int, int]) -> dict:
    """Diagnose one scenario; tallies per (sensor, band, hider, outcome), side-by-side
    pairs, and end to end."""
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
    pairs: collections.Counter = collections.Counter()
    errors: dict = {b: [] for b in BANDS}
    ends: collections.Counter = collections.Counter()
    world, n, detect_s = World(sc), 0, 0.0
    fused_errors: list[float] = []
    for k in range(sc.n_frames):
        f = world.step()
        bodies = [BodyPose.from_joints(j) for j in f.joints]
        people = np.asarray(f.torso)[:, :2]
        seen_any = np.zeros(len(bodies), dtype=bool)
        best = np.zeros(len(bodies))     # share of each person's image visible, best unit
        glimpsed = np.zeros(len(bodies), dtype=bool)    # some pixel visible, torso in range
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
            share = np.zeros(len(bodies))
            owner = matching(people, dxy)
            own = np.zeros(len(people), dtype=bool)
            own[owner[owner >= 0]] = True
            pairs["twice"] += twice_reported(people, dxy, owner)
            pairs["unit_frames"] += 1
            for i, body in enumerate(bodies):
                z = geo.to_optical(body.joint("torso"))[2]
                if not geo.depth_range[0] <= z <= geo.depth_range[1]:
                    continue
                whole = int(np.count_nonzero(canvas.ideal([body])[1] == 0))
                if whole and visible[i]:
                    glimpsed[i] = True
                if not whole or visible[i] < MIN_VISIBLE * whole:
                    continue
                seen_any[i] = True
                v = visible[i] / whole
                share[i] = v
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
            side_by_side(people, share, outcome, own, pairs)
            np.maximum(best, share, out=best)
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
        fused = fuser.fuse(all_dets)
        count = len(fused)
        well_seen = int(np.count_nonzero(best >= PAIR_VISIBLE))
        ends["where_60"] += count == well_seen
        ends["where_60_40"] += well_seen <= count <= truth
        fxy = np.array([h.position[:2] for h in fused]).reshape(-1, 2)
        ends["where_right"] += counted_right(fxy, people, best >= PAIR_VISIBLE, glimpsed)
        if len(fxy) and well_seen:
            gap = np.hypot(*(fxy[:, None, :] - people[best >= PAIR_VISIBLE][None]
                             ).transpose(2, 0, 1))
            rows, cols = linear_sum_assignment(gap)
            fused_errors.extend(gap[rows, cols][gap[rows, cols] <= NEAR].tolist())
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
    ends["where_error_m"] = float(np.median(fused_errors)) if fused_errors else float("nan")
    return {"tally": tally, "ends": ends, "errors": errors, "frames": n, "sensors": list(units),
            "pairs": pairs}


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
    pairs = r["pairs"]
    print("\nSide by side (pairs both >= 0.6 visible to a unit, kept apart / pairs):",
          {f"{lo:g}-{hi:g} m": f"{pairs[(lo, hi), 'apart']}/{pairs[(lo, hi), 'pairs']}"
           for lo, hi in PAIR_BANDS},
          f"reported twice: {pairs['twice']} in {pairs['unit_frames']} unit frames")
    print("\nEnd to end:", {m: round(v, 4) for m, v in r["ends"].items()}, "\n", flush=True)
    errors = r["errors"]
    print("Floor error (m) of detected people, median / p90 by band:",
          {f"{b[0]:.1f}": (round(float(np.median(errors[b])), 3),
                           round(float(np.percentile(errors[b], 90)), 3))
           for b in BANDS if errors[b]}, "\n", flush=True)


def sweep_table(name: str, runs: dict) -> None:
    """Print the pairs kept apart, by distance band, for each walker spacing (Markdown)."""
    print(f"## {name}: people side by side, by walkers' min_spacing\n")
    print("| min_spacing | " + " | ".join(f"{lo:g}-{hi:g} m apart" for lo, hi in PAIR_BANDS)
          + " | reported twice (unit frames) | /where = 60 % seen "
          "| /where right | /where error m | detect ms |")
    print("|---" * (len(PAIR_BANDS) + 6) + "|")
    for spacing, r in runs.items():
        p = r["pairs"]
        cells = []
        for band in PAIR_BANDS:
            total = p[(band, "pairs")]
            cells.append(f"{p[(band, 'apart')] / total:.3f} ({total})" if total else "-")
        print(f"| {spacing:g} | " + " | ".join(cells)
              + f" | {p['twice']} ({p['unit_frames']}) | {r['ends']['where_60']:.3f} | "
              f"{r['ends']['where_right']:.3f} | {r['ends']['where_error_m']:.3f} | "
              f"{r['ends']['detect_ms']:.2f} |", flush=True)
    print("\nWhy pairs were not kept apart (outcome of the member missed, pairs):\n")
    for spacing, r in runs.items():
        p = r["pairs"]
        print(f"- min_spacing {spacing:g}: " + "; ".join(
            f"{lo:g}-{hi:g} m " + ", ".join(f"{o} {p[((lo, hi), o)]}" for o in OUTCOMES
                                            if p[((lo, hi), o)])
            for lo, hi in PAIR_BANDS if p[((lo, hi), "pairs")]))
    print()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0].replace("\n", " "),
        epilog="Outcomes: " + ", ".join(OUTCOMES) + " (see the module docstring).")
    parser.add_argument("scenarios", nargs="+", help="scenario files (config/scenarios/...)")
    parser.add_argument("--duration", type=float, default=20.0, help="seconds of each")
    parser.add_argument("--size", type=int, nargs=2, default=(320, 240),
                        metavar=("W", "H"), help="capture resolution of every unit")
    parser.add_argument("--spacing", type=float, nargs="+", metavar="M",
                        help="run each scenario with its walkers this far apart at least "
                             "(min_spacing, m), once per value: the side-by-side table")
    parser.add_argument("--people", type=int, metavar="N",
                        help="with --spacing: this many walkers instead of the scenario's")
    args = parser.parse_args(argv)
    if args.duration <= 0:
        parser.error(f"need --duration > 0, got {args.duration}")
    if args.people is not None and args.people < 1:
        parser.error(f"need --people >= 1, got {args.people}")
    if args.spacing and min(args.spacing) < 0:
        parser.error(f"need --spacing >= 0, got {min(args.spacing)}")
    size = tuple(args.size)
    for name in args.scenarios:
        if not args.spacing:
            report(name, run(scenario_with(name, args.duration), size))
            continue
        runs = {}
        for spacing in args.spacing:
            print(f"# {name}, min_spacing {spacing:g} m ...", file=sys.stderr, flush=True)
            runs[spacing] = run(scenario_with(name, args.duration, spacing, args.people), size)
        sweep_table(name, runs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
