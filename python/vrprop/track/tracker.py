"""The reference tracking pipeline, a frame at a time: what the native tracker implements.

segment (LUT in ROIs, candidate regions) -> per candidate: crop -> network -> position from depth
-> refine -> agreement; the region choice then takes the candidate the fitted prop agrees with best
(region.choose, agreement.py). Where the refinement returns ties (other poses fitting the depth
about as well), the one agreeing with the region best is taken if it agrees over tie_agreement
better than its choice: colours in the wrong places, or a silhouette the region does not fill,
show a wrong pose that the depth fits well. Where the depth's choice turned away from the last
frame's pose, a tie continuing the track needs only keep_agreement: the depth alone does not turn
a track the silhouette agreed with. The segmenter's ROIs and the last accepted refinement
carry over between frames (both cleared when the prop is lost); every `search_every` frames, and after a
frame that agreed poorly, the whole frame is searched again, so that a track on the wrong object
comes back. A search's candidates include the region followed as a frame between searches
segments it (in the ROIs), unless one of them is that region: classified over the whole frame
among clutter, the prop's pixels can merge with blocks of its colours into regions ranked below
the blocks. A search fits the region the track follows first, then the other candidates in rank,
and ends at the first fit agreeing trusted_above (settled_above for an acquisition, with no track
held): tracks on clutter agree far less than that, and fitting eight more regions costs a pizza
seconds. A track is kept while its region agrees at least lost_below,
but started, or moved to another region, only on one agreeing acquire_above: a loose fit to
clutter must not take a track that has none to lose. An acquisition (no track held) that no
candidate convinces (none agrees wider_below) fits the regions next in rank too (`wider` more per
depth step), and takes one of those only on a fit agreeing wider_below and switch_margin better
than the best of the first: colour and size rank a prop showing one colour (a pizza seen from
below) under clutter showing two, while a loose fit to clutter is likelier among more regions.
Between searches only the region the track follows is fitted (when one of the candidates overlaps
it): a fit costs tens of milliseconds, and a track that has gone wrong shows in its own agreement.

A region that holds more than the fitted prop explains (same-coloured clutter merged with it, or a
prop-sized part cut from a larger region: region.py) is trimmed to the fitted prop's surroundings
and fitted again, `trims` times at most; the refit is kept when it agrees better with the whole
candidate (a refit judged on the trimmed region alone would be judged on what the first fit chose
to keep). The crop, the position and the refinement then see the prop without the clutter, and
the ROIs follow the prop. While tracking, a region holding that much beyond the surroundings of
the last frame's fitted prop is also fitted trimmed to those: clutter merged with it can pull the
first fit off the prop (a block against a face fits as the face, centimetres away), and a trim
around a fit that is off keeps the clutter.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..props.bundle import Bundle
from .agreement import agreement, depth_shown, hidden, near_silhouette, rendered_faces, seen_through, sections_shown
from .crop import crop_box, network_input
from .geometry import rotation_deg
from .network import Network
from .position import PositionOptions, position_from_depth
from .refine import SAME_POSE_DEG, DepthRefiner, RefineOptions, Refinement
from .region import BACKGROUND, choose, iou, trim
from .segment import Segmentation, Segmenter


@dataclass(frozen=True)
class TrackOptions:
    search_every: int = 10      # frames: how often the whole frame is searched for a better region
    search_below: float = 0.3   # a frame agreeing less than this searches the whole frame next frame
    trusted_above: float = 0.6  # a search with a track held ends at a fit agreeing this well, the region followed
                                # fitted first (tracks on clutter agreed 0.33-0.48, props fitted right 0.6-0.95;
                                # eight more fits cost a pizza 1-4 s)
    settled_above: float = 0.8  # ... and an acquisition at one agreeing this well (a cup's first fit agreeing 0.6 was
                                # a worse fit of it than the next region's, 0.94)
    lost_below: float = 0.15    # no candidate agrees this well: the prop is lost (no pose explains the region)
    acquire_above: float = 0.3  # a track starts, or moves to another region, only on a fit agreeing this well
                                # (loose fits to clutter of the prop's colours agree 0.15-0.25)
    wider: int = 5              # regions per depth step a wider search adds (beyond RegionOptions.candidates)
    wider_below: float = 0.6    # ... when no track is held and no candidate agrees this well, and takes one of
                                # those only on a fit agreeing this well (props fitted right agree 0.6-0.95, loose
                                # fits to clutter up to 0.5; a pizza seen from below ranked below blocks showing two)
    trims: int = 2              # refits of a region trimmed to the fitted prop's surroundings, at most
    trim_share: float = 0.1     # a region is trimmed when more than this share of it lies beyond those surroundings
    tie_agreement: float = 0.15  # a tie of the refinement's replaces its choice only when agreeing this much better
                                 # (a box seen face-on, one face filling the view: its half turn about that face
                                 # agreed 0.075 better; the pizza's right fold 0.29)
    keep_agreement: float = 0.0  # ... but a tie continuing the track, when the choice turned away from the last
                                 # frame's pose, when agreeing this much better (a cup fitted 13 degrees off
                                 # agreed 0.91, the depth's choice the next frame 100 degrees off 0.80)


@dataclass
class Prediction:
    R: np.ndarray                       # the network's rotation (camera frame)
    weights: np.ndarray                 # the network's weights
    t_depth: np.ndarray | None          # position from depth, None without enough depth
    box: tuple[int, int, int]           # the network's crop (u0, v0, side)
    sections: np.ndarray                # (H, W) the segmentation: section index or BACKGROUND
    refined: Refinement | None = None   # the pose taken: the refinement's choice, or one of its ties agreeing better;
                                        # None without a position from depth or with refinement off
    network_input: np.ndarray | None = None  # (S, S, 3) uint8 flattened crop
    raw: np.ndarray | None = None            # the network's raw outputs
    agreement: float = 0.0              # 0..1, how well the pose explains its region (agreement.py)
    candidates: int = 1                 # regions fitted this frame
    depth_fit: Refinement | None = None  # what the refinement returned (its choice and ties)
    followed_added: bool = False        # this frame's search added the region followed (Tracker._region_followed)


class Tracker:
    """Tracks one prop. `refine`: True for the default RefineOptions, False for none (the network's
    pose as it is), or RefineOptions."""

    def __init__(self, bundle: Bundle, intrinsics, refine: bool | RefineOptions = True,
                 position: PositionOptions = PositionOptions(), options: TrackOptions = TrackOptions()):
        self.bundle, self.k, self.position_options, self.options = bundle, intrinsics, position, options
        self.network = Network(bundle, intrinsics)
        self.segmenter = Segmenter(bundle, focal_px=float(intrinsics.fx),
                                   centre=(float(intrinsics.cx), float(intrinsics.cy)))
        refine_options = refine if isinstance(refine, RefineOptions) else None
        self.refiner = DepthRefiner(bundle.model, intrinsics, refine_options) if refine is not False else None
        self.fit_cap = (refine_options or RefineOptions()).fit_cap
        self.face_sections = bundle.model.vertex_sections[bundle.model.faces[:, 0]]
        self.stage_ms: dict[str, float] = {}
        self.previous = None   # the last frame's accepted Refinement: a start, the tie-breaker, the flip gate
        self.previous_near = None  # with it, the surroundings of the prop fitted last frame (bool, H x W)
        self.region_mask = None  # the region followed last frame (bool, H x W)
        self.region_box = None  # and its box (u0, v0, u1, v1)
        self.since_search = 0
        self.search_next = True

    def __call__(self, rgb: np.ndarray, depth: np.ndarray) -> Prediction | None:
        """One frame (RGB uint8, depth metres with 0 = none); `self.stage_ms` then holds what each
        stage took, summed over the candidates (segment, network, position, refine, agreement). None
        when the prop is not seen, or no pose explains what was seen (agreement below lost_below)."""
        clock = time.perf_counter()
        self.stage_ms = {}

        def lap(stage):
            nonlocal clock
            now = time.perf_counter()
            self.stage_ms[stage] = self.stage_ms.get(stage, 0.0) + 1000 * (now - clock)
            clock = now

        search_all = self.search_next or self.since_search + 1 >= self.options.search_every
        self.since_search = 0 if search_all else self.since_search + 1
        acquiring = self.region_box is None
        found = [c for c in self.segmenter.candidates(rgb, depth, search_all, self.region_box,
                                                      self.options.wider if acquiring else 0) if c.centroid is not None]
        followed = self._region_followed(rgb, depth, found) if search_all and not acquiring else []
        found += followed
        candidates, further = [c for c in found if not c.wider], [c for c in found if c.wider]
        lap("segment")
        if not candidates:
            return self._lose()
        incumbent = self._incumbent(candidates)
        if incumbent is not None:   # the region followed first; between searches the only one fitted
            candidates.insert(0, candidates.pop(incumbent))
            incumbent = 0
            if not search_all:
                candidates = candidates[:1]
        enough = self.options.settled_above if acquiring else self.options.trusted_above
        fitted = self._fit_until(enough, rgb, depth, candidates, lap)
        candidates = candidates[:len(fitted)]
        agreements = [p.agreement for p, _, _ in fitted]
        switch_margin = self.segmenter.options.region.switch_margin
        pick = choose(agreements, incumbent, switch_margin)
        if further and agreements[pick] < self.options.wider_below:
            # An acquisition nothing convinced: the regions next in rank too, one taken only on a convincing
            # fit (wider_below) that agrees clearly better.
            more = self._fit_until(enough, rgb, depth, further, lap)
            candidates, fitted = candidates + further[:len(more)], fitted + more
            agreements = [p.agreement for p, _, _ in fitted]
            wider_pick = choose(agreements, pick, switch_margin)
            pick = wider_pick if agreements[wider_pick] >= self.options.wider_below else pick
        if pick != incumbent and agreements[pick] < self.options.acquire_above:
            pick = incumbent   # nothing else is convincing: the track stays where it is, or is lost
        if pick is None or agreements[pick] < self.options.lost_below:
            return self._lose()
        p, chosen, near = fitted[pick]
        p.candidates, p.followed_added = len(candidates), bool(followed)
        self.segmenter.follow(chosen)
        self.region_mask = chosen.sections != BACKGROUND
        self.region_box = _box(self.region_mask)
        self.previous = p.refined if p.refined is not None and p.refined.accepted else None
        self.previous_near = near if self.previous is not None else None
        self.search_next = p.agreement < self.options.search_below
        return p

    def _fit_until(self, enough: float, rgb, depth, regions: list[Segmentation], lap) -> list:
        """_fit_trimmed of each region in turn, until a fit agrees `enough` (the prop: tracks on clutter
        agree far less)."""
        fitted = []
        for seg in regions:
            fitted.append(self._fit_trimmed(rgb, depth, seg, lap))
            if fitted[-1][0].agreement >= enough:
                break
        return fitted

    def _region_followed(self, rgb, depth, found: list[Segmentation]) -> list[Segmentation]:
        """A search's extra candidate: the region followed as a frame between searches segments it
        (the candidate of the ROIs' overlapping last frame's region most), unless one of `found` is
        that region. Classified over the whole frame among clutter, the prop's pixels can merge with
        blocks of its colours into regions ranked below the blocks, and the search would then choose
        among clutter alone (a box tracked at 0.9 was left for a block at 0.34)."""
        between = [c for c in self.segmenter.candidates(rgb, depth, False, self.region_box) if c.centroid is not None]
        if (i := self._incumbent(between)) is None:
            return []
        followed = between[i]
        mask, same = followed.sections != BACKGROUND, self.segmenter.options.region.same_region
        return [] if any(iou(mask, c.sections != BACKGROUND) > same for c in found) else [followed]

    def _lose(self) -> None:
        """The prop is not (or no longer) seen: the next frame searches the whole frame afresh."""
        self.segmenter.follow(None)
        self.previous, self.previous_near, self.region_mask, self.region_box = None, None, None, None
        self.search_next = True

    def _fit_trimmed(self, rgb, depth, seg: Segmentation, lap) -> tuple[Prediction, Segmentation, np.ndarray | None]:
        """The prop fitted to a candidate region, the region it was fitted to at last and the fitted
        prop's surroundings: trimmed to the fitted prop's surroundings and fitted again while that
        agrees better; while tracking, then the fit to the region trimmed to the last frame's
        surroundings, if that agrees better still (each judged on the whole candidate)."""
        p, near = self._fit(rgb, depth, seg, lap)
        first = seg
        for _ in range(self.options.trims):
            if near is None or (trimmed := self._trimmed(seg, near)) is None:
                break
            q, q_near = self._fit(rgb, depth, trimmed, lap, judged_on=first)
            if not q.agreement > p.agreement:
                break
            p, near, seg = q, q_near, trimmed
        if self.previous_near is not None and (last := self._trimmed(first, self.previous_near)) is not None:
            q, q_near = self._fit(rgb, depth, last, lap, judged_on=first)
            if q.agreement > p.agreement:
                p, near, seg = q, q_near, last
        return p, seg, near

    def _trimmed(self, seg: Segmentation, near: np.ndarray) -> Segmentation | None:
        """`seg` trimmed to `near`, or None when that would clear at most trim_share of it (or all)."""
        kept = trim(seg.sections, near)
        if seg.count - int((kept != BACKGROUND).sum()) <= self.options.trim_share * seg.count:
            return None
        trimmed = self.segmenter.segmentation(kept)
        return trimmed if trimmed.centroid is not None else None

    def _fit(self, rgb, depth, seg: Segmentation, lap, judged_on: Segmentation | None = None
             ) -> tuple[Prediction, np.ndarray | None]:
        """The prop fitted to one region: crop, network, position, refinement, agreement with
        `judged_on` (default: the region itself; a trimmed region's refit is judged on the whole
        candidate, whose pixels beyond the refit's own surroundings do not count anyway); and the
        fitted prop's surroundings (agreement.near_silhouette), None without a pose."""
        judge = (judged_on or seg).sections
        b = self.bundle
        box = crop_box(seg.centroid, b.crop.side_for(seg.spread))
        flat = network_input(rgb, box, b.input_size, self.segmenter.lut, self.segmenter.palette)
        net = self.network(flat, box)
        lap("network")
        verts = b.model.deformed(net.weights) @ net.R.T
        t = position_from_depth(verts, b.model.faces, self.k, seg.sections != BACKGROUND, seg.centroid, depth,
                                self.position_options)
        lap("position")
        refined = self.refiner(seg.sections, depth, net.R, t, net.weights, self.previous) \
            if self.refiner is not None and t is not None else None
        lap("refine")
        p = Prediction(net.R, net.weights, t, box, seg.sections, refined, flat, net.raw, depth_fit=refined)
        near = None
        if t is not None:   # the refined pose and its cost, else the network's placed by depth
            if refined is not None and refined.accepted:
                p.agreement, drawn = self._agreement(judge, refined, depth)
                # Poses the depth cannot tell apart: the silhouette decides.
                taken = best_tie(p.agreement, refined.ties, lambda tie: self._agreement(judge, tie, depth),
                                 self._tie_margin(refined))
                if taken is not None:
                    p.refined, p.agreement, drawn = taken
            else:
                p.agreement, drawn = self._agreement(judge, Refinement(net.R, t, net.weights, 0, None, False), depth)
            near = near_silhouette(drawn)
        lap("agreement")
        return p, near

    def _tie_margin(self, choice: Refinement):
        """tie -> how much better than the refinement's `choice` the tie must agree to replace it:
        tie_agreement, or keep_agreement for a tie continuing the track (within SAME_POSE_DEG of the
        last frame's pose) when the choice turned away from it. The depth alone turned the track
        there (its ties fit within tie_margin), while the silhouette, which tells turned poses
        apart, agreed with the track last frame."""
        o, last = self.options, self.previous
        if last is None or rotation_deg(choice.R, last.R) <= SAME_POSE_DEG:
            return lambda tie: o.tie_agreement
        return lambda tie: o.keep_agreement if rotation_deg(tie.R, last.R) <= SAME_POSE_DEG else o.tie_agreement

    def _agreement(self, judge: np.ndarray, fit: Refinement, depth: np.ndarray) -> tuple[float, np.ndarray]:
        """How well the prop posed as `fit` agrees with the region `judge` (its cost when accepted; a
        pose not fitted to the depth is neither trusted nor rejected; its silhouette's pixels hidden
        by something nearer not counted, those seen through weighed), and the sections it shows."""
        b = self.bundle
        posed = b.model.deformed(fit.weights) @ fit.R.T + fit.t
        drawn_faces = rendered_faces(posed, b.model.faces, self.k, judge.shape)   # drawn once: sections and depth
        drawn = sections_shown(drawn_faces, self.face_sections)
        drawn_depth = depth_shown(drawn_faces)
        hidden_px = hidden(judge, drawn, drawn_depth, depth)
        through_px = seen_through(judge, drawn, drawn_depth, depth)
        return agreement(judge, drawn, fit.residual_m if fit.accepted else None, self.fit_cap, hidden_px, through_px), drawn

    def _incumbent(self, candidates: list[Segmentation]) -> int | None:
        """The candidate the track is on: the one overlapping last frame's region most (intersection
        over union). A region merged with clutter holds all of the track's pixels too, but fewer
        of its own; more pixels where the track was would pick it over the prop's own part."""
        if self.region_mask is None:
            return None
        last, last_count = self.region_mask, int(self.region_mask.sum())
        overlaps = []
        for c in candidates:
            shared = int(((c.sections != BACKGROUND) & last).sum())
            overlaps.append(shared / (c.count + last_count - shared))
        return int(np.argmax(overlaps)) if max(overlaps) > 0 else None


def best_tie(chosen: float, ties: list, agree, margin_of):
    """Of the refinement's `ties`, the one `agree(tie)` -> (agreement, drawn) rates best among those
    agreeing over `margin_of(tie)` better than the choice's `chosen`: (tie, agreement, drawn), else
    None. A tie is not rated when it could not agree that much better (agreement is at most 1)."""
    best = None
    for tie in ties:
        bar = chosen + margin_of(tie)
        if bar >= 1.0:
            continue
        a, drawn = agree(tie)
        if a > bar and (best is None or a > best[1]):
            best = (tie, a, drawn)
    return best


def _box(mask: np.ndarray) -> tuple[int, int, int, int] | None:
    vv, uu = np.nonzero(mask)
    return (int(uu.min()), int(vv.min()), int(uu.max()) + 1, int(vv.max()) + 1) if len(vv) else None
