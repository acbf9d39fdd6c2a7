"""Depth refinement (the tracker's step after position): the network's rotation and weights and the
position from depth, fitted to the segmented pixels' depths by ICP (Levenberg-Marquardt).

The network sees a 96 px colour crop and gets the rotation to a few degrees; the depth camera sees
the same pixels in 3D, a few millimetres apart. Each segmented pixel with depth becomes a point
labelled with its section, and is paired with the nearest point of the same section on the
camera-facing side of the mesh (section labels keep a box's faces from sliding onto one another,
and pull a rotation the network got badly wrong back towards the colours' places). The residual is
point-to-plane (how far along the mesh normal the point lies) plus a small point-to-point share
(it keeps a single visible face from sliding in its own plane; larger, it slows every fit, since
each point's nearest sample lies right under it and holds the pose where it is); the unknowns are
a small rotation about the prop's origin, a translation and, for blend-shape props, the weights
(the mesh is linear in them). Levenberg-Marquardt takes a step only when it lowers the cost (the
capped RMS residual), and a fit ends once a step lowers it by a negligible share, once the
normal equations promise no step that would, or after a few trials in a row that did not lower
it; pairs far off for the residuals' spread are down-weighted (Tukey). A blend-shape prop is
fitted twice, holding the weights for the first steps and with them free from the start: from a
pose well off, free weights can bend the mesh to fit the wrong pose (seen edge-on, a folded pizza
turned 50 degrees fits its few depth points about as well), while from weights well off, holding
them tilts the pose to fit the wrong shape. The lower cost wins.

The network's flips (3-8 % of frames more than 45 degrees off, often a half or quarter turn
about one of the prop's axes, which its shape alone would allow) are sought too: each of those
turns, from the fit and from the start, is fitted briefly on a subset of the points, and the best
few fitting within turn_ties_within of the fit are fitted in full (the best of them taken if it
fits better, all of them ties): a cup turned about its axis with the handle hidden fits its depth
within a few % of the truth, so a brief turn near the truth need not look better than the fit.
When tracking, the last frame's pose is fitted from as well, and the flip search runs only when
the best fit is clearly worse than the last frame's (a flip of the network's is otherwise undone
by the fit from the last frame's pose). Fits
within turn_margin of the lowest cost are ties the depth cannot settle (a box face seen alone
fits its half turn about its normal as well): the last frame's pose decides them, or without one
the network's. The other poses that fit within tie_margin of the chosen one's cost are returned
with it as ties: the depth alone does not always know the prop (seen from above, a deeply folded
pizza read as a shallow fold and turned 43 degrees fitted its depth 18 % better than the truth, and
among clutter, turned 49 degrees, a third better),
and the tracker lets the silhouette decide among them. The start is returned, marked not
accepted, when nothing fits better than it (or the start is not finite). A fit that comes within
joined_deg of an earlier fit's rotation (and its weights), costing more, ends there: it would only
crawl along the same valley to end beside it.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from .geometry import rotation_deg
from .region import BACKGROUND, depth_edges


SAME_POSE_DEG = 10.0   # fits turned at most this far apart are one pose (a flip is 90 degrees or more)
TIE_WEIGHTS = 0.1      # and whose weights are at most this far apart (a deep fold read as a shallow one: 0.7)


@dataclass
class RefineOptions:
    max_points: int = 1200         # segmented pixels with depth used per frame (evenly picked)
    iterations: int = 20           # pose evaluations (pairings) at most, tried steps included
    damping: float = 1e-3          # Levenberg-Marquardt's starting damping (relative to the diagonal)
    hold_weights: int = 5          # blend-shape props: evaluations the second fit holds the weights for
    turns: bool = True             # also try the quarter and half turns about the prop's axes (flips)
    turn_evaluations: int = 6      # evaluations each turn is tried for before the best is fitted in full
    turn_points: int = 600         # depth points the turns are tried on (300 missed some of the pizza's)
    turn_ties: int = 3             # brief turns fitted in full at most (best first), each a tie for the silhouette
    turn_ties_within: float = 1.3  # ... those costing at most this times the fit on the subset (a cup 116 degrees
                                   # off about its axis cost 0.39 mm, the truth 0.40, a turn 13 degrees off 0.42)
    turn_margin: float = 0.05      # fits within this share of the lowest cost are ties (a face seen alone
                                   # fits its half turn within 1-3 %; flips seen were 7-11 % worse)
    point_to_point: float = 0.01   # share of the point-to-point residual beside point-to-plane (0.1
                                   # took 20 evaluations to converge, 0.01 takes 5-8, and fits better)
    converged: float = 1e-4        # a fit ends when a step lowers its cost by less than this share
    rejections: int = 3            # ... or after this many trial steps in a row that did not lower it (its
                                   # damping grown 64x: it sits in the pairs' noise); 0 = never
    min_points: int = 60           # fewer than this: nothing to refine from
    min_scale: float = 0.002       # metres: the Tukey scale never falls below the depth noise
    weight_prior: float = 1e-8     # pull towards the starting weights (m^2 of residual per unit weight):
                                   # only enough to keep a blend shape the depth cannot see where it was
    edge_jump: float = 0.02        # metres: pixels on depth edges this steep (mixed depths) are not used
    fit_cap: float = 0.01          # metres: residual cap of the cost that decides which steps are taken
    turns_when_cost_above: float = 0.0  # metres: the flip search only for a fit costing more (right fits
                                   # cost 0.5-0.9 mm at 0.7 m, flips of over 45 degrees 1.2 mm and more); 0 = always
    turns_when_tracking_above: float = 1.3  # tracking: the flip search only when the best fit costs more than
                                   # this times the last frame's (frame-to-frame costs vary a few %); 0 = always
    tie_margin: float = 0.5        # other poses fitting within this share of the chosen one's cost are returned as
                                   # ties for the silhouette to decide (a deep fold read as shallow and turned 43-49
                                   # degrees fitted the depth 18 % better than the truth, among clutter 31-34 %)
    joined_deg: float = 0.5        # a fit that a step leaves turned within this of an earlier fit, its weights
    joined_weights: float = 0.05   # within this, and costing more has joined that fit: it ends (it would crawl
                                   # along the same valley, 16 evaluations seen to close 0.3 % of the cost); 0 = never


@dataclass
class Refinement:
    R: np.ndarray
    t: np.ndarray
    weights: np.ndarray
    points: int          # depth points it was fitted to
    residual_m: float    # the cost (capped RMS residual, metres) of the pose returned
    accepted: bool       # False: the start is returned unchanged (too few points, or no step fit better)
    ties: list = field(default_factory=list)  # other poses fitting about as well (tie_margin): Refinements
    pairings: int = 0    # times the depth points (or the flip search's subset) were paired: the refinement's cost


def splitmix64(state: int):
    """Uniform doubles in [0, 1) from SplitMix64, the generator the native tracker uses too, so
    that both draw the very same surface samples from a seed."""
    mask = (1 << 64) - 1
    while True:
        state = (state + 0x9E3779B97F4A7C15) & mask
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        yield ((z ^ (z >> 31)) >> 11) * 2.0 ** -53


class SurfaceSamples:
    """Points spread evenly over a prop's surface, each a fixed barycentric mix of one face's
    corners, so that they follow the blend shapes: p(w) = P0 + sum_k w_k PB_k. Faces are drawn by
    area (the inverse of the running sum of areas), then a point uniform over the face."""

    def __init__(self, model, count: int = 4000, seed: int = 0):
        tri = model.vertices[model.faces].astype(np.float64)
        edge1, edge2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        c = np.cross(edge1, edge2)
        area = 0.5 * np.sqrt(c[:, 0] * c[:, 0] + c[:, 1] * c[:, 1] + c[:, 2] * c[:, 2])
        running = np.cumsum(area)
        draws = splitmix64(seed)
        u = np.array([next(draws) for _ in range(3 * count)]).reshape(count, 3)
        face = np.minimum(np.searchsorted(running, u[:, 0] * running[-1], side="right"), len(area) - 1)
        r1, r2 = np.sqrt(u[:, 1]), u[:, 2]
        bary = np.stack([1 - r1, r1 * (1 - r2), r1 * r2], -1)
        self.face, self.faces, self.bary = face, model.faces, bary
        corners = model.faces[face]                                                 # (S, 3)
        self.P0 = (bary[..., None] * model.vertices[corners]).sum(1)
        self.PB = (bary[None, ..., None] * model.blend_shapes[:, corners]).sum(2)   # (n, S, 3)
        self.section = model.vertex_sections[corners[:, 0]]

    def points(self, w: np.ndarray) -> np.ndarray:
        return self.P0 + np.tensordot(w, self.PB, axes=1) if len(w) else self.P0.copy()

    def normals(self, verts: np.ndarray) -> np.ndarray:
        """Unit outward normals of each sample's face for mesh vertices `verts` (the deformed shape)."""
        tri = verts[self.faces[self.face]]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def depth_points(sections: np.ndarray, depth: np.ndarray, k, options: RefineOptions):
    """The segmented pixels with depth, off depth edges, as camera-frame points (N, 3) and their sections (N,)."""
    use = (sections != BACKGROUND) & (depth > 0) & ~depth_edges(depth, options.edge_jump)
    vv, uu = np.nonzero(use)
    if len(vv) > options.max_points:
        pick = np.linspace(0, len(vv) - 1, options.max_points).round().astype(int)
        vv, uu = vv[pick], uu[pick]
    z = depth[vv, uu].astype(np.float64)
    q = np.stack([(uu - k.cx) / k.fx * z, (vv - k.cy) / k.fy * z, z], -1)
    return q, sections[vv, uu].astype(np.int64)


def _skew_rows(a: np.ndarray) -> np.ndarray:
    """(N, 3) -> (N, 3, 3) matrices [a]x."""
    z = np.zeros(len(a))
    return np.stack([np.stack([z, -a[:, 2], a[:, 1]], -1), np.stack([a[:, 2], z, -a[:, 0]], -1),
                     np.stack([-a[:, 1], a[:, 0], z], -1)], 1)


def choose(fits: list, margin: float, previous_R: np.ndarray | None):
    """Of fits (R, t, w, cost), first the network's, those within `margin` of the lowest cost are
    ties. When tracking, the tie turned least from the last frame's rotation wins if it is a
    different pose (over 10 degrees from the lowest cost's), the lowest cost if they are the same
    pose; without tracking, the first tie."""
    best = min(fits, key=lambda f: f[3])
    near = [f for f in fits if f[3] * (1 - margin) <= best[3]]
    if previous_R is None:
        return near[0]
    nearest = max(near, key=lambda f: float(np.trace(f[0].T @ previous_R)))   # largest trace: smallest turn
    return nearest if rotation_deg(nearest[0], best[0]) > SAME_POSE_DEG else best


def distinct_ties(best, fits: list, margin: float) -> list:
    """Of fits (R, t, w, cost), those within `margin` of `best`'s cost (choose's rule) that are
    another pose than `best` and than each other (turned over SAME_POSE_DEG apart, or their weights
    over TIE_WEIGHTS apart), in fits' order."""
    def same(f, g):
        return rotation_deg(f[0], g[0]) <= SAME_POSE_DEG and np.linalg.norm(f[2] - g[2]) <= TIE_WEIGHTS
    out = []
    for f in fits:
        if f[3] * (1 - margin) <= best[3] and not any(same(f, g) for g in [best] + out):
            out.append(f)
    return out


def damped_step(H: np.ndarray, g: np.ndarray, free: int, damping: float) -> np.ndarray:
    """Levenberg-Marquardt's step over the first `free` unknowns (the rest held at 0)."""
    step = np.zeros(len(H))
    Hf = H[:free, :free]
    step[:free] = -np.linalg.solve(Hf + damping * np.diag(np.diag(Hf)) + 1e-12 * np.eye(free), g[:free])
    return step


def settled(H: np.ndarray, g: np.ndarray, free: int, cost: float, share: float) -> bool:
    """Whether the normal equations (over the first `free` unknowns) promise no step that lowers
    `cost` by `share` of it: the Gauss-Newton step's predicted drop of the squared cost, g^T H^-1 g,
    is under what that would take. At a minimum the pairs' noise still moves each trial's cost by a
    few parts in 10^4, and without this a fit spent ~10 evaluations growing the damping to its
    ceiling before it ended."""
    gain = -float(g[:free] @ damped_step(H, g, free, 0.0)[:free])
    return gain < (1 - (1 - share) ** 2) * cost ** 2


class DepthRefiner:
    """Refines (R, t, w) of one prop against a frame's segmented depth; one per prop, reused per frame."""

    def __init__(self, model, intrinsics, options: RefineOptions | None = None):
        self.model, self.k, self.options = model, intrinsics, options or RefineOptions()
        self.samples = SurfaceSamples(model)
        self.turns = [Rotation.from_rotvec(np.radians(a) * axis).as_matrix() for axis in np.eye(3) for a in (90, 180, -90)]

    def __call__(self, sections: np.ndarray, depth: np.ndarray, R: np.ndarray, t: np.ndarray,
                 w: np.ndarray, previous: Refinement | None = None) -> Refinement:
        """Refines the start (R, t, w); `previous`: the last frame's accepted refinement when tracking."""
        self._pairings = 0
        result = self._refine(sections, depth, R, t, w, previous)
        result.pairings = self._pairings
        return result

    def _refine(self, sections, depth, R, t, w, previous):
        o = self.options
        q, q_section = depth_points(sections, depth, self.k, o)
        start = Refinement(R, t, w, len(q), float("nan"), False)
        if len(q) < o.min_points or not all(np.all(np.isfinite(x)) for x in (R, t, w)):
            return start
        R, t, w = R.copy(), np.asarray(t, np.float64).copy(), np.asarray(w, np.float64).copy()
        pairs = self._pairs(q, q_section, R, t, w)
        if pairs is None:
            return start
        start.residual_m = self._cost(pairs, len(q))
        made = []   # every full fit, free and held: where the ties are drawn from
        fits = [self._fit_both(q, q_section, R, t, w, pairs, [], made)]
        tracking = previous is not None and all(np.all(np.isfinite(x)) for x in (previous.R, previous.t, previous.weights))
        # Tracking: the last frame's pose is a start too, and among fits the depth cannot tell apart
        # it decides (a box face seen alone fits its half turn about its normal as well).
        if tracking:
            Rp, tp, wp = (np.asarray(x, np.float64) for x in (previous.R, previous.t, previous.weights))
            if (pp := self._pairs(q, q_section, Rp, tp, wp)) is not None:
                fits.append(self._fit_both(q, q_section, Rp, tp, wp, pp, fits, made))
        lowest = min(fits, key=lambda f: f[3])
        if o.turns and self._flips_wanted(lowest[3], previous if tracking else None):
            if (turned := self._best_turn(q, q_section, lowest, (R, t, w), fits, made)) is not None:
                fits.append(turned)
        best = choose(fits, o.turn_margin, previous.R if tracking else None)
        if not best[3] < start.residual_m:
            return start
        ties = [Refinement(f[0], f[1], f[2].astype(np.float32), len(q), f[3], True) for f in distinct_ties(best, made, o.tie_margin)]
        return Refinement(best[0], best[1], best[2].astype(np.float32), len(q), best[3], True, ties)

    def _flips_wanted(self, cost: float, previous: Refinement | None) -> bool:
        """Whether to run the flip search after fits costing `cost` at best."""
        o = self.options
        if previous is not None:
            return o.turns_when_tracking_above <= 0 or cost > o.turns_when_tracking_above * previous.residual_m
        return o.turns_when_cost_above <= 0 or cost > o.turns_when_cost_above

    def _best_turn(self, q, q_section, fitted, start, earlier, made):
        """The network's flips: each half and quarter turn about the prop's axes, from the fit `fitted`
        (whose remaining error is then the flip alone) and from the start (a fit can slide off towards
        a wrong shape before a turn would have helped), briefly fitted with the weights held on a few
        of the points; the best turn_ties of them costing at most turn_ties_within times `fitted` on
        those points, each turned over SAME_POSE_DEG from every fit made, fitted in full (each
        ending if it joins one of the `earlier` fits; all of them in `made`, the ties' source). The
        best of those if it fits better than `fitted`, else None."""
        o = self.options
        pick = np.linspace(0, len(q) - 1, min(o.turn_points, len(q))).round().astype(int)
        qs, ss = q[pick], q_section[pick]
        pairs = self._pairs(qs, ss, fitted[0], fitted[1], fitted[2])
        short = []
        for (Rf, tf, wf), S in itertools.product((fitted[:3], start), self.turns):
            pc = self._pairs(qs, ss, Rf @ S, tf, wf)
            if pc is not None:
                short.append(self._fit(qs, ss, Rf @ S, tf, wf, pc, o.turn_evaluations, o.turn_evaluations))
        if not short or pairs is None:
            return None
        bar, best, tried = o.turn_ties_within * self._cost(pairs, len(qs)), None, 0
        for Rc, tc, wc, cost in sorted(short, key=lambda f: f[3]):
            if cost > bar or tried >= o.turn_ties:
                break
            if any(rotation_deg(Rc, m[0]) < SAME_POSE_DEG for m in made):
                continue   # a turn back onto a fit already made
            tried += 1
            if (full_pairs := self._pairs(q, q_section, Rc, tc, wc)) is None:
                continue
            full = self._fit_both(q, q_section, Rc, tc, wc, full_pairs, earlier, made)
            if best is None or full[3] < best[3]:
                best = full
        return best if best is not None and best[3] < fitted[3] else None

    def _fit_both(self, q, q_section, R, t, w, pairs, earlier, made):
        """The fit from (R, t, w); for blend-shape props the better of a fit with the weights free
        and one holding them for its first steps (see the module's note). `earlier`: the fits (R, t,
        w, cost) already made on these points; every fit made here is appended to `made`."""
        fits = [self._fit(q, q_section, R, t, w, pairs, 0, self.options.iterations, earlier)]
        if len(w):
            fits.append(self._fit(q, q_section, R, t, w, pairs, self.options.hold_weights, self.options.iterations,
                                  earlier + fits))
        made += fits
        return min(fits, key=lambda f: f[3])

    def _joined(self, R, w, cost, earlier) -> bool:
        """Whether a fit at (R, w) costing `cost` has joined one of the `earlier` fits: turned and
        shaped as it within joined_deg and joined_weights, and costing more. Going on, it would
        crawl along that fit's valley (a face sliding in its own plane) to end near it."""
        o = self.options
        return o.joined_deg > 0 and any(
            cost > e[3] and rotation_deg(R, e[0]) <= o.joined_deg and np.linalg.norm(w - e[2]) <= o.joined_weights
            for e in earlier)

    def _fit(self, q, q_section, R, t, w, pairs, hold_weights: int, budget: int, earlier=()):
        """Levenberg-Marquardt from (R, t, w): a step is taken only if it lowers the cost. Returns
        (R, t, w, cost) after at most `budget` evaluations, the first `hold_weights` moving the pose
        alone (fewer once the pose alone has settled or had `rejections` trials rejected), or once a
        step with everything free lowers the cost by less than `converged` of it, once the fit has
        settled with everything free, after `rejections` trials in a row that did not lower the
        cost, or once any step leaves the fit joined to one of the `earlier` fits."""
        o, n, w_start = self.options, len(w), w
        cost = self._cost(pairs, len(q))
        damping, evaluations, holding, rejected = o.damping, 1, hold_weights > 0, 0
        while evaluations < budget:
            H, g = self._normal_equations(pairs, R, w, w_start)
            step_small = False
            while evaluations < budget:
                holding = holding and evaluations <= hold_weights
                free = 6 if holding else len(H)
                if settled(H, g, free, cost, o.converged):
                    if holding:
                        holding = False
                        continue
                    step_small = True
                    break
                step = damped_step(H, g, free, damping)
                R_new, t_new = Rotation.from_rotvec(step[:3]).as_matrix() @ R, t + step[3:6]
                w_new = np.clip(w + step[6:], 0.0, 1.0) if n else w
                trial = self._pairs(q, q_section, R_new, t_new, w_new)
                evaluations += 1
                trial_cost = self._cost(trial, len(q)) if trial is not None else np.inf
                if trial_cost < cost:
                    flat = cost - trial_cost < o.converged * cost
                    R, t, w, pairs, cost = R_new, t_new, w_new, trial, trial_cost
                    damping, rejected = max(damping / 3, 1e-7), 0
                    small = np.linalg.norm(step[:3]) < 1e-4 and np.linalg.norm(step[3:6]) < 1e-5
                    step_small = (free == len(H) and (flat or small)) or self._joined(R, w, cost, earlier)
                    break
                damping *= 4
                rejected += 1
                if o.rejections and rejected >= o.rejections:
                    if holding:
                        holding, rejected = False, 0
                        continue
                    step_small = True
                    break
            if step_small or damping > 1e4:
                break
        return R, t, w, cost

    def _normal_equations(self, pairs, R, w, w_net):
        """Gauss-Newton H, g (mean over pairs, Tukey-weighted on the point-to-plane residual) for
        the unknowns (small rotation about the prop's origin, translation, weights)."""
        o, n = self.options, len(w)
        i, j, a, normal, e = pairs
        plane = (normal * e).sum(1)
        c = 4.685 * max(o.min_scale, 1.4826 * float(np.median(np.abs(plane))))   # Tukey's biweight
        tw = np.where(np.abs(plane) < c, (1 - (plane / c) ** 2) ** 2, 0.0)
        J_w = np.einsum("ab,ksb->sak", R, self.samples.PB[:, j]) if n else np.zeros((len(i), 3, 0))
        J_pt = np.concatenate([-_skew_rows(a), np.broadcast_to(np.eye(3), (len(i), 3, 3)), J_w], 2)  # d e / d unknowns
        J_plane = np.einsum("sa,sap->sp", normal, J_pt)
        H = (J_plane * tw[:, None]).T @ J_plane + o.point_to_point * np.einsum("sap,saq,s->pq", J_pt, J_pt, tw)
        g = (J_plane * tw[:, None]).T @ plane + o.point_to_point * np.einsum("sap,sa,s->p", J_pt, e, tw)
        H, g = H / max(tw.sum(), 1.0), g / max(tw.sum(), 1.0)
        if n:
            H[6:, 6:] += o.weight_prior * np.eye(n)
            g[6:] += o.weight_prior * (w - w_net)
        return H, g

    def _cost(self, pairs, total: int) -> float:
        """How well a pose fits: RMS over all depth points of the point-to-plane residual plus the
        point-to-point share, each capped at fit_cap (points without a pair count at the cap), so a
        fit cannot look better by pushing pairs out."""
        o = self.options
        _, _, _, normal, e = pairs
        cap2 = o.fit_cap ** 2
        plane2 = np.minimum((normal * e).sum(1) ** 2, cap2)
        point2 = np.minimum((e * e).sum(1), cap2)
        return float(np.sqrt((plane2.sum() + o.point_to_point * point2.sum() + (total - len(e)) * cap2 * (1 + o.point_to_point)) / total))

    def _pairs(self, q, q_section, R, t, w):
        """Each depth point's nearest camera-facing mesh point of its own section: (point index,
        sample index, sample relative to the origin turned into the camera, sample normal, residual vector)."""
        self._pairings += 1
        verts = self.model.deformed(w.astype(np.float32))
        a_all = self.samples.points(w) @ R.T
        x_all = a_all + t
        n_all = self.samples.normals(verts) @ R.T
        facing = (n_all * x_all).sum(1) < 0
        ii, jj = [], []
        for s in np.unique(q_section):
            cand = np.nonzero(facing & (self.samples.section == s))[0]
            mine = np.nonzero(q_section == s)[0]
            if len(cand) == 0:
                continue
            _, nearest = cKDTree(x_all[cand]).query(q[mine])
            ii.append(mine)
            jj.append(cand[nearest])
        if not ii:
            return None
        i, j = np.concatenate(ii), np.concatenate(jj)
        if len(i) < self.options.min_points:
            return None
        return i, j, a_all[j], n_all[j], x_all[j] - q[i]
