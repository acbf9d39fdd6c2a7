"""Which of the segmented pixels are the prop (the region choice, a stage of its own).

Of what the colour LUT finds, only one connected region is the prop: same-coloured clutter
elsewhere must neither move the centroid nor widen the ROIs, and a search of the whole frame
(the prop lost, or the periodic check) must not lock onto it. The rule: of the 8-connected
regions (after closing gaps of up to `join` pixels: a section lost to shadow, sensor speckle),
the one showing the most of the prop's sections (at least `section_pixels` each), then the one
holding the most pixels. With depth,
regions do not reach across depth edges, and regions that cannot be the prop are passed over: too
large for the prop at their depth (too spread, or more pixels than it could show: a box-sized
block merged with it), or flat (paint on a wall, a poster, a screen).

Colour alone cannot tell a prop from another object wearing the same colours (the pizza wears all
of the box's), and a block of the prop's colours just in front of it joins its region. So the stage
hands the tracker its best few regions, and the best few found when parted at finer depth steps
(`candidates`); the tracker fits the prop to each (network, position, refinement) and
`choose` takes the one the fitted prop agrees with best (agreement.py); the region the track is
on keeps it unless another agrees clearly better. A wider search (`ranked`) hands over the regions
next in rank as well, for an acquisition the first few did not convince (tracker.py).

Clutter of the prop's colours resting against it at its own depth joins its region at every depth
step. Such a region is not passed over: it gives prop-sized parts as candidates (`parts`) when it
is too large to be the prop, or shows one colour in two patches (a prop shows each of its colours
once). Patches are parted by colour, depth steps and creases, where the surface turns sharply (a
block's face against the prop's); a part grows from one patch by touching patches of colours it
does not show yet, as far as the prop could reach from there. The tracker's fit then trims a part,
or any region, to the fitted prop's surroundings (`trim`) and fits again.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

BACKGROUND = 255  # the section maps' value for "no section"


@dataclass(frozen=True)
class RegionOptions:
    join: int = 2                 # pixels: gaps this wide between a region's parts are closed
    section_pixels: int = 10      # pixels a section needs in a region to count as shown there
    min_pixels: int = 30          # regions smaller than this are never judged by depth
    depth_jump: float = 0.1       # metres: more than a prop's own steps (a handle), less than prop to wall
    part_jump: float = 0.03       # metres: regions parted at these finer steps are candidates too (a block in
                                  # the prop's colours just in front of it; the prop's own steep sides part too,
                                  # so the regions of the coarser depth_jump stay candidates)
    same_region: float = 0.9      # a finer region overlapping a candidate by more IoU than this is that one
    ring: int = 6                 # pixels around a region whose depths tell whether it occludes its surroundings
    size_margin: float = 1.25     # a region's RMS spread may exceed the prop's radius by this factor (depth
                                  # noise and perspective) before it is too large to be the prop
    area_margin: float = 1.25     # ... and its pixels the disc of the prop's radius at its depth by this factor
                                  # (a box covers at most 0.69 of that disc, the pizza 0.39; perspective ~1.3x)
    candidates: int = 3           # regions fitted per frame at most: the prop, and the likeliest impostors
    candidate_pixels: int = 30    # smaller regions are never candidates (too few pixels to fit the prop to)
    switch_margin: float = 0.1    # another region takes the track only when it agrees this much better
    parts: int = 3                # prop-sized parts of merged regions (too large, or a colour twice), fitted as candidates
    part_seeds: int = 8           # the largest one-colour patches of such regions a part grows from
    part_reach: float = 1.5       # a part: the patches reaching within this many prop radii of its seed's centre
                                  # (image and depth); the prop's centre is within one radius of any of its points
    crease_deg: float = 40.0      # degrees between surface normals that part two surfaces of one colour (a block's
                                  # face against the prop's); 0: patches are parted by colour and depth steps only
    crease_px: int = 4            # pixels: normals are taken across twice this and compared this far to each side
                                  # (depth comes in millimetre steps, ~1.5 pixels at 0.5 m)
    crease_smooth: int = 2        # pixels: depth is averaged over the square of this radius first (sensor noise)


def depth_edges(depth: np.ndarray, jump: float) -> np.ndarray:
    """Pixels whose 3x3 neighbourhood spans more than `jump` metres of depth, and pixels without
    depth (0): stereo cameras lose depth along the very edges that separate a prop from the wall."""
    near = np.where(depth > 0, depth, np.inf).astype(np.float32)
    square = np.ones((3, 3), np.uint8)
    return (cv2.dilate(depth.astype(np.float32), square) - cv2.erode(near, square) > jump) | (depth <= 0)


def box_mean(depth: np.ndarray, radius: int) -> np.ndarray:
    """(H, W) float64: each pixel's mean depth over the square of `radius` around it, of the pixels
    with depth (0 where none has)."""
    valid = depth > 0
    total = _box_sum(np.where(valid, depth, 0).astype(np.float64), radius)
    count = _box_sum(valid.astype(np.float64), radius)
    return np.where(count > 0, total / np.maximum(count, 1), 0.0)


def _box_sum(a: np.ndarray, radius: int) -> np.ndarray:
    """Sums over the square of `radius` (nothing beyond the frame), along rows and then columns,
    each from its first term to its last: the native plugin adds in the same order, so both find
    the same creases wherever they start summing."""
    for axis in (1, 0):
        pad = [(0, 0), (0, 0)]
        pad[axis] = (radius, radius)
        padded, n = np.pad(a, pad), a.shape[axis]
        total = np.take(padded, np.arange(n), axis=axis)
        for j in range(1, 2 * radius + 1):
            total = total + np.take(padded, np.arange(j, j + n), axis=axis)
        a = total
    return a


def creases(depth: np.ndarray, focal_px: float, centre: tuple[float, float], options: RegionOptions,
            box: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """(H, W) bool: pixels where the surface turns by more than crease_deg, from the normals at
    crease_px to either side (in a row or a column) of the depth averaged over crease_smooth; only
    inside `box` (u0, v0, u1, v1; default the whole frame), the same answer there as for the whole
    frame (what a pixel's answer depends on lies within 2 crease_px + crease_smooth of it)."""
    o, (cx, cy) = options, centre
    s = o.crease_px
    full_h, full_w = depth.shape
    u0, v0, u1, v1 = box or (0, 0, full_w, full_h)
    reach = 2 * s + o.crease_smooth
    x0, y0, x1, y1 = max(0, u0 - reach), max(0, v0 - reach), min(full_w, u1 + reach), min(full_h, v1 + reach)
    z = box_mean(depth[y0:y1, x0:x1], o.crease_smooth)
    h, w = z.shape
    v, u = np.mgrid[y0:y1, x0:x1].astype(np.float64)
    points = np.stack([(u - cx) * z / focal_px, (v - cy) * z / focal_px, z], -1)
    has = z > 0
    du, dv = np.zeros_like(points), np.zeros_like(points)
    ok_u, ok_v = np.zeros((h, w), bool), np.zeros((h, w), bool)
    du[:, s:-s], ok_u[:, s:-s] = points[:, 2 * s:] - points[:, :-2 * s], has[:, 2 * s:] & has[:, :-2 * s]
    dv[s:-s], ok_v[s:-s] = points[2 * s:] - points[:-2 * s], has[2 * s:] & has[:-2 * s]
    normal = np.stack([du[..., 1] * dv[..., 2] - du[..., 2] * dv[..., 1],
                       du[..., 2] * dv[..., 0] - du[..., 0] * dv[..., 2],
                       du[..., 0] * dv[..., 1] - du[..., 1] * dv[..., 0]], -1)
    ok = ok_u & ok_v
    length = np.sqrt(normal[..., 0] * normal[..., 0] + normal[..., 1] * normal[..., 1] + normal[..., 2] * normal[..., 2])
    cos_max = math.cos(math.radians(o.crease_deg))   # the C library's, as the native plugin's
    out = np.zeros((h, w), bool)

    def turned(a, b):  # the normals at a and b (index tuples) both known and more than crease_deg apart
        dot = normal[a][..., 0] * normal[b][..., 0] + normal[a][..., 1] * normal[b][..., 1] \
            + normal[a][..., 2] * normal[b][..., 2]
        return ok[a] & ok[b] & (dot < cos_max * length[a] * length[b])

    out[:, s:-s] |= turned((slice(None), slice(0, -2 * s)), (slice(None), slice(2 * s, None)))
    out[s:-s] |= turned((slice(0, -2 * s), slice(None)), (slice(2 * s, None), slice(None)))
    marked = np.zeros((full_h, full_w), bool)
    marked[v0:v1, u0:u1] = out[v0 - y0:v1 - y0, u0 - x0:u1 - x0]
    return marked


class RegionChooser:
    """Chooses the prop's region in a section map. `radius` (metres) and `focal_px` enable the
    depth rules; without them (or without depth) only colour and connectivity decide."""

    def __init__(self, n_sections: int, options: RegionOptions = RegionOptions(),
                 radius: float | None = None, focal_px: float | None = None, centre: tuple[float, float] | None = None):
        self.n_sections, self.options, self.radius, self.focal_px = n_sections, options, radius, focal_px
        self.centre = centre  # the principal point (cx, cy): without it, patches are not parted at creases

    def __call__(self, sections: np.ndarray, depth: np.ndarray | None = None) -> np.ndarray:
        """(H, W) bool: the segmented pixels of the best-scoring region (colour and depth alone)."""
        found = self.candidates(sections, depth, limit=1)
        return found[0] if found else np.zeros(sections.shape, bool)

    def candidates(self, sections: np.ndarray, depth: np.ndarray | None = None,
                   limit: int | None = None, keep: tuple[int, int, int, int] | None = None) -> list[np.ndarray]:
        """The regions that may be the prop (`ranked`, without a wider search)."""
        return self.ranked(sections, depth, limit, keep)[0]

    def ranked(self, sections: np.ndarray, depth: np.ndarray | None = None, limit: int | None = None,
               keep: tuple[int, int, int, int] | None = None, wider: int = 0) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Masks (H, W) bool of the regions that may be the prop, best score first, at most `limit`
        (default options.candidates); impossible ones are left out unless all are (then the best).
        With depth, then the regions found when parted at the finer part_jump that are not already
        there (a block of the prop's colours just in front of or behind it merges with it at the
        coarser step, and the merged region may be too large to be the prop), then the prop-sized
        parts of merged regions (`parts`) not already there. keep: the box
        (u0, v0, u1, v1) of the region the track followed last frame; when no candidate reaches into
        it, the region holding most segmented pixels there is a candidate too (a search of the whole
        frame must not drop the track's own region for clutter that shows more of its colours).
        Returns those, and the `wider` regions next in rank at each depth step not already there
        (a wider search: a prop showing one colour ranks below blocks showing two)."""
        o = self.options
        limit = o.candidates if limit is None else limit
        if self.focal_px is None or self.radius is None:
            depth = None
        fg = sections != BACKGROUND
        if not fg.any():
            return [], []
        coarse_regions = self._components(sections, fg, depth, o.depth_jump)
        coarse_all = self._ranked(coarse_regions, fg, depth, limit + wider)
        coarse = coarse_all[:limit]   # the ranking's first `limit` do not depend on how many are asked for
        found, fine_all = list(coarse), []
        if depth is not None:
            fine_regions = self._components(sections, fg, depth, o.part_jump)
            fine_all = self._ranked(fine_regions, fg, depth, limit + wider)
            found += [part for part in fine_all[:limit] if all(iou(part, m) <= o.same_region for m in coarse)]
            for part in self.parts(fine_regions, sections, fg, depth, limit):
                if all(iou(part, m) <= o.same_region for m in found):
                    found.append(part)
        if keep is not None:
            u0, v0, u1, v1 = keep
            reached = any(m[v0:v1, u0:u1].any() for m in found)
            if not reached and (kept := self._kept(coarse_regions[0], fg, depth, keep)) is not None:
                found.append(kept)
        further = []
        for region in coarse_all[limit:] + fine_all[limit:]:
            if all(iou(region, m) <= o.same_region for m in found + further):
                further.append(region)
        return found, further

    def _kept(self, labels: np.ndarray, fg: np.ndarray, depth: np.ndarray | None,
              keep: tuple[int, int, int, int]) -> np.ndarray | None:
        """Of the regions `labels` (at depth_jump), the one holding most segmented pixels inside
        the box `keep`, or None."""
        u0, v0, u1, v1 = keep
        inside = np.bincount(labels[v0:v1, u0:u1][fg[v0:v1, u0:u1]], minlength=int(labels.max()) + 1)
        inside[0] = 0
        best = int(np.argmax(inside))
        return self._mask(labels == best, fg, depth is not None) if inside[best] > 0 else None

    def _ranked(self, regions: tuple, fg: np.ndarray, depth: np.ndarray | None, limit: int) -> list[np.ndarray]:
        """The best `limit` of `regions` (as _components gives them)."""
        o = self.options
        labels, stats, score, counts = regions
        score = score.copy()   # the impossible ones are passed over here only
        if depth is not None:
            impossible = self.impossible(labels, stats, fg, counts, depth)
            if not impossible[score >= 0].all():
                score[impossible] = -1
        order = np.argsort(-score, kind="stable")  # ties: the lowest label first
        chosen = [c for c in order[:1] if score[c] >= 0]
        chosen += [c for c in order[1:] if score[c] >= 0 and counts[c] >= o.candidate_pixels][:max(0, limit - 1)]
        return [self._mask(labels == c, fg, depth is not None) for c in chosen[:limit]]

    def _components(self, sections: np.ndarray, fg: np.ndarray, depth: np.ndarray | None, jump: float):
        """The connected regions (labels, stats as connectedComponentsWithStats, score, pixels per
        label) when regions do not reach across depth steps over `jump`; label 0 and labels without
        a segmented pixel score -1."""
        k = 2 * self.options.join + 1
        grown = cv2.dilate(fg.astype(np.uint8), np.ones((k, k), np.uint8))
        if depth is not None:  # a prop held in front of same-coloured clutter touches it only in the image
            grown[depth_edges(depth, jump)] = 0
        n, labels, stats, _ = cv2.connectedComponentsWithStats(grown, connectivity=8)
        region = labels[fg]
        score = self._score(region, sections[fg], n)
        counts = np.bincount(region, minlength=n)
        score[counts == 0] = -1  # no segmented pixel: a ring the dilation left beyond a depth edge, not a region
        score[0] = -1  # label 0 is the background
        return labels, stats, score, counts

    def parts(self, regions: tuple, sections: np.ndarray, fg: np.ndarray, depth: np.ndarray,
              limit: int) -> list[np.ndarray]:
        """Prop-sized parts (masks) of the best `limit` by score of `regions` (as _components gives
        them at part_jump), the `parts` best scoring. A region is parted into patches (`_patches`)
        and gives parts when it is too large to be the prop or shows a colour in two patches.
        Around each of the part_seeds largest patches a part grows (`_grown`); it holds those
        patches and the region's pixels beside them in no patch (on a crease or a depth step)."""
        o = self.options
        labels, stats, score, counts = regions
        best = [c for c in np.argsort(-score, kind="stable")[:limit] if score[c] >= 0]
        extents = {c: self._extent(labels, stats, fg, c, depth) for c in best if counts[c] >= o.min_pixels}
        judged = [c for c, e in extents.items() if e is not None]
        patches = []  # (pixels, region label, section, patch mask) of the regions parted
        for c, own in self._patches(labels, stats, fg, sections, depth, judged).items():
            colours = [s for _, _, s, _ in own]
            if extents[c][2] or len(set(colours)) < len(colours):   # too large, or a colour shown twice
                patches += own
        patches.sort(key=lambda x: -x[0])  # stable: ties keep region, section, patch order
        in_patch = {c: np.zeros(fg.shape, bool) for _, c, _, _ in patches}
        for _, c, _, q in patches:
            in_patch[c] |= q
        band = self._crease_band_kernel()
        cut = []
        for _, c, section, patch in patches[:o.part_seeds]:
            near = self._near(patch, depth)
            grown = self._grown(patch, section, [(t, q) for _, cq, t, q in patches if cq == c], near)
            joined = grown | (cv2.dilate(grown.astype(np.uint8), band).astype(bool) & ~in_patch[c])
            part = self._mask(labels == c, fg, True) & near & joined
            if all(iou(part, other) <= o.same_region for other in cut):
                cut.append(part)
        scores = [self._score(part[fg].astype(np.int64), sections[fg], 2)[1] for part in cut]
        return [cut[i] for i in np.argsort(-np.array(scores, np.int64), kind="stable")[:o.parts]]

    def _patches(self, labels: np.ndarray, stats: np.ndarray, fg: np.ndarray, sections: np.ndarray,
                 depth: np.ndarray, regions: list[int]) -> dict[int, list]:
        """Region label -> its patches (pixels, label, section, mask), at least candidate_pixels
        each: one colour, no crease (`creases`); the regions of `labels` do not cross part_jump
        steps already."""
        o = self.options
        parted = np.zeros(fg.shape, bool)   # no pixel of a region lies on a part_jump step (_components)
        if o.crease_deg > 0 and self.centre is not None:
            for c in regions:   # only where the regions are: the creases of the whole frame cost ~80 ms here
                x, y, bw, bh = stats[c, :4]
                parted |= creases(depth, self.focal_px, self.centre, o, (x, y, x + bw, y + bh))
        out = {}
        for c in regions:
            region = (labels == c) & fg
            out[c] = []
            for s in range(self.n_sections):
                one = (region & (sections == s) & ~parted).astype(np.uint8)
                n, patch, pstats, _ = cv2.connectedComponentsWithStats(one, connectivity=8)
                out[c] += [(int(pstats[p, cv2.CC_STAT_AREA]), c, s, patch == p) for p in range(1, n)
                           if pstats[p, cv2.CC_STAT_AREA] >= o.candidate_pixels]
        return out

    def _near(self, patch: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """(H, W) bool: within part_reach prop radii of the patch's centre, in the image and (where
        known) in depth: where the prop could reach from one of its patches."""
        o = self.options
        vv, uu = np.nonzero(patch)
        z = float(np.median(depth[vv, uu]))
        reach_px = o.part_reach * self.radius * self.focal_px / z
        v, u = np.mgrid[0:patch.shape[0], 0:patch.shape[1]]
        near = (u - uu.mean()) ** 2 + (v - vv.mean()) ** 2 <= reach_px ** 2
        return near & ((depth <= 0) | (np.abs(depth - z) <= o.part_reach * self.radius))

    def _grown(self, seed: np.ndarray, section: int, patches: list[tuple[int, np.ndarray]],
               near: np.ndarray) -> np.ndarray:
        """The seed patch grown by the largest of `patches` (section, mask; largest first) touching
        it of a colour it does not show yet, while one reaches `near` (the seed's `_near`): a prop
        shows each of its colours once, so a block's face of a colour it already shows is clutter."""
        band = self._crease_band_kernel()
        grown, shown = seed.copy(), {section}
        while True:
            touching = cv2.dilate(grown.astype(np.uint8), band).astype(bool)
            joining = [(t, q) for t, q in patches if t not in shown and (q & touching).any() and (q & near).any()]
            if not joining:
                return grown
            shown.add(joining[0][0])
            grown |= joining[0][1]

    def crease_band(self) -> int:
        """Pixels beside a crease or a depth step that `creases` marks: there the normals compared,
        or the depths averaged for them, straddle it."""
        return 2 * self.options.crease_px + self.options.crease_smooth

    def _crease_band_kernel(self) -> np.ndarray:
        """The square that dilates a mask across that band."""
        return np.ones((2 * self.crease_band() + 1,) * 2, np.uint8)

    def _score(self, labels: np.ndarray, sections: np.ndarray, n: int) -> np.ndarray:
        """(n,) the rank of each label's region: sections shown (at least section_pixels), then pixels."""
        per_section = np.bincount(labels * self.n_sections + sections, minlength=n * self.n_sections)
        per_section = per_section.reshape(n, self.n_sections)
        shown = (per_section >= self.options.section_pixels).sum(1)
        return shown.astype(np.int64) * (1 << 40) + per_section.sum(1)

    @staticmethod
    def _mask(region: np.ndarray, fg: np.ndarray, with_depth: bool) -> np.ndarray:
        best = region.astype(np.uint8)
        if with_depth:  # its own pixels on the depth edge, cut off above, join it again
            best = cv2.dilate(best, np.ones((3, 3), np.uint8))
        return fg & best.astype(bool)

    def impossible(self, labels: np.ndarray, stats: np.ndarray, fg: np.ndarray, counts: np.ndarray,
                   depth: np.ndarray) -> np.ndarray:
        """(n,) bool, for regions of at least min_pixels: too large (RMS spread, in metres at the
        region's median depth, over size_margin x the prop's radius, or more pixels than area_margin
        x the disc of that radius there), or flat. A prop occludes what lies behind it, so of the
        unsegmented pixels within `ring` px of it at least min_pixels lie more than depth_jump
        behind its median depth, and more of them than lie that far in front (a slanted wall has
        both). Most of that ring may be the prop itself (a shadowed side, a section the colours
        missed, at the prop's own depth): those count neither way."""
        o = self.options
        out = np.zeros(len(counts), bool)
        ring_kernel = np.ones((2 * o.ring + 1, 2 * o.ring + 1), np.uint8)
        for c in np.nonzero(counts >= o.min_pixels)[0]:
            if c == 0:
                continue
            found = self._extent(labels, stats, fg, c, depth)
            if found is None:
                continue
            (v0, v1, u0, u1), z, large = found
            local, d = labels[v0:v1, u0:u1], depth[v0:v1, u0:u1]
            ring = cv2.dilate((local == c).astype(np.uint8), ring_kernel).astype(bool) & (local == 0) \
                & ~fg[v0:v1, u0:u1] & (d > 0)
            around = d[ring]
            behind, in_front = int((around > z + o.depth_jump).sum()), int((around < z - o.depth_jump).sum())
            flat = len(around) >= o.min_pixels and not (behind >= o.min_pixels and behind > in_front)
            out[c] = flat or large
        return out

    def _extent(self, labels: np.ndarray, stats: np.ndarray, fg: np.ndarray, c: int, depth: np.ndarray):
        """Region c's segmented pixels' box grown by `ring` (v0, v1, u0, u1), their median depth and
        whether they spread too far, or hold too many pixels, for the prop there; None with fewer
        than min_pixels depths."""
        o = self.options
        h, w = labels.shape
        # Its segmented pixels, sought in its bounding box (from connectedComponentsWithStats) only.
        x, y, bw, bh = stats[c, :4]
        vv, uu = np.nonzero((labels[y:y + bh, x:x + bw] == c) & fg[y:y + bh, x:x + bw])
        vv, uu = vv + y, uu + x
        v0, v1 = max(0, vv.min() - o.ring), min(h, vv.max() + o.ring + 1)
        u0, u1 = max(0, uu.min() - o.ring), min(w, uu.max() + o.ring + 1)
        d = depth[v0:v1, u0:u1]
        inside = (labels[v0:v1, u0:u1] == c) & fg[v0:v1, u0:u1] & (d > 0)
        if inside.sum() < o.min_pixels:
            return None
        z = float(np.median(d[inside]))
        spread = np.sqrt(uu.var() + vv.var())
        disc_px = np.pi * (self.radius * self.focal_px / z) ** 2
        large = spread * z / self.focal_px > o.size_margin * self.radius or len(vv) > o.area_margin * disc_px
        return (v0, v1, u0, u1), z, bool(large)


def choose(agreements: list[float], incumbent: int | None, switch_margin: float) -> int:
    """The candidate to follow: the best agreeing, except that the one the track is on
    (`incumbent`, or None) keeps it unless another agrees better by switch_margin."""
    best = int(np.argmax(agreements))
    if incumbent is not None and agreements[best] < agreements[incumbent] + switch_margin:
        return incumbent
    return best


def trim(sections: np.ndarray, near: np.ndarray) -> np.ndarray:
    """The section map with every segmented pixel outside `near` (bool, the fitted prop's
    surroundings) cleared: clutter its region merged with, which the fit need not explain."""
    return np.where(near, sections, BACKGROUND).astype(np.uint8)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two masks (0 when both are empty)."""
    union = int((a | b).sum())
    return int((a & b).sum()) / union if union else 0.0
