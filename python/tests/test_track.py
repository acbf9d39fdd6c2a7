"""The tracking reference's golden data (native_plugin/tests/data/tracking/<prop> and
data/clutter/box, which hold the native tracker to this reference) must be what the reference computes today: regenerated into a
temporary folder, every stage's figures agree with the committed ones. After a deliberate change
to a stage, regenerate it with `python -m vrprop.track.golden`."""
from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
COMMITTED = REPO / "native_plugin" / "tests" / "data" / "tracking"


@pytest.mark.parametrize("name", ["box", "pizza"])   # a rigid prop and a blend-shape one
def test_golden_tracking_data_is_what_the_reference_computes_today(name, tmp_path):
    from vrprop.track.golden import export_prop
    committed = json.loads((COMMITTED / name / "golden.json").read_text())
    _expect_same_golden(export_prop(name, len(committed["frames"]), committed["seed"], tmp_path), COMMITTED / name)


def test_golden_frames_among_clutter_are_what_the_reference_computes_today(tmp_path):
    from vrprop.track.golden import CLUTTER_OUT, export_clutter
    fresh = export_clutter("box", tmp_path)
    _expect_same_golden(fresh, CLUTTER_OUT / fresh.name)
    frames = json.loads((fresh / "golden.json").read_text())["frames"]
    assert frames[0]["candidates"] > 3   # the parts of the region merged with the clutter were fitted too


def test_golden_frames_where_the_track_follows_its_part_of_a_merged_region_are_what_the_reference_computes_today(tmp_path):
    from vrprop.track.golden import CLUTTER_OUT, export_clutter
    fresh = export_clutter("cup", tmp_path)
    _expect_same_golden(fresh, CLUTTER_OUT / fresh.name)
    frames = json.loads((fresh / "golden.json").read_text())["frames"]
    # Frame 1 fits only the region followed: the cup's part (as on frame 0), not the whole merged region.
    assert frames[1]["candidates"] == 1 and frames[1]["segmented_pixels"] < 1.05 * frames[0]["segmented_pixels"]


def test_golden_frames_where_a_crease_parts_the_prop_from_a_block_of_its_colour_are_what_the_reference_computes_today(tmp_path):
    from vrprop.track.golden import CLUTTER_OUT, export_clutter
    fresh = export_clutter("pizza", tmp_path)
    _expect_same_golden(fresh, CLUTTER_OUT / fresh.name)
    frames = json.loads((fresh / "golden.json").read_text())["frames"]
    # The pizza shows 9 600 px; the region it merged with the block's top holds 24 700. Without the
    # crease no candidate but the merged region holds it, and no fit to that agrees 0.3.
    assert frames[0]["agreement"] > 0.7 and frames[0]["segmented_pixels"] < 10_000


def test_golden_frames_where_a_tie_is_taken_are_what_the_reference_computes_today(tmp_path):
    from vrprop.track.golden import TIES_OUT, export_ties
    fresh = export_ties(tmp_path)
    _expect_same_golden(fresh, TIES_OUT / fresh.name)
    frames = json.loads((fresh / "golden.json").read_text())["frames"]
    taken = [f for f in frames if f["refine"]["taken"]["R"] != f["refine"]["result"]["R"]]
    assert taken, "no frame takes a tie: the tracker's choice among the refinement's ties is not held"


def test_golden_frames_where_a_search_adds_the_region_followed_are_what_the_reference_computes_today(tmp_path):
    from vrprop.track.golden import FOLLOWED_OUT, export_followed
    fresh = export_followed(tmp_path)
    _expect_same_golden(fresh, FOLLOWED_OUT / fresh.name)
    frames = json.loads((fresh / "golden.json").read_text())["frames"]
    assert not frames[0]["region_followed_added"]     # an acquisition: no track, nothing followed
    assert frames[1]["region_followed_added"], "the search of frame 1 no longer needs the region followed added"


def test_golden_frames_where_a_tie_continuing_the_track_is_kept_are_what_the_reference_computes_today(tmp_path):
    from vrprop.track.geometry import rotation_deg
    from vrprop.track.golden import KEPT_OUT, export_kept
    fresh = export_kept(tmp_path)
    _expect_same_golden(fresh, KEPT_OUT / fresh.name)
    frames = json.loads((fresh / "golden.json").read_text())["frames"]
    R = lambda pose: np.asarray(pose["R"])   # noqa: E731
    first, second = (f["refine"] for f in frames)
    assert rotation_deg(R(first["taken"]), R(first["result"])) > 45, "frame 0 no longer takes a turn's tie"
    # Frame 1: the depth's choice turned away from the track, and the tie continuing it was kept.
    assert rotation_deg(R(second["result"]), R(second["previous"])) > 45
    assert rotation_deg(R(second["taken"]), R(second["previous"])) < 10, "the tie continuing the track was not kept"


def test_golden_frames_where_an_acquisition_searches_wider_are_what_the_reference_computes_today(tmp_path):
    from vrprop import props
    from vrprop.synth.camera import Intrinsics
    from vrprop.track.golden import WIDER_OUT, depth_metres, export_wider
    from vrprop.track.segment import Segmenter
    from vrprop.track.tracker import TrackOptions
    fresh = export_wider(tmp_path)
    _expect_same_golden(fresh, WIDER_OUT / fresh.name)
    frames = json.loads((fresh / "golden.json").read_text())["frames"]
    # Frame 0: the first regions' best fit did not convince, so the regions next in rank were fitted too.
    k, bundle = Intrinsics(), props.load(REPO / "samples" / "props" / fresh.name)
    rgb = cv2.cvtColor(cv2.imread(str(fresh / frames[0]["color"])), cv2.COLOR_BGR2RGB)
    depth = depth_metres(cv2.imread(str(fresh / frames[0]["depth"]), cv2.IMREAD_UNCHANGED))
    first = [c for c in Segmenter(bundle, focal_px=k.fx, centre=(k.cx, k.cy)).candidates(rgb, depth, True)
             if c.centroid is not None]
    assert frames[0]["agreement"] < TrackOptions().wider_below and frames[0]["candidates"] > len(first)


def _expect_same_golden(fresh_dir: Path, committed_dir: Path) -> None:
    committed = json.loads((committed_dir / "golden.json").read_text())
    fresh = json.loads((fresh_dir / "golden.json").read_text())
    assert committed["frames"], f"{committed_dir}: no golden frames"
    assert fresh["surface_samples"] == committed["surface_samples"]
    assert fresh["refine_options"] == committed["refine_options"]
    for i, (a, b) in enumerate(zip(fresh["frames"], committed["frames"], strict=True)):
        for image in ("color", "depth", "classes", "sections", "input"):
            assert np.array_equal(cv2.imread(str(fresh_dir / a[image]), cv2.IMREAD_UNCHANGED),
                                  cv2.imread(str(committed_dir / b[image]), cv2.IMREAD_UNCHANGED)), f"frame {i} {image}"
        assert (a["segmented_pixels"], a["crop_box"], a["rois_after"]) == (b["segmented_pixels"], b["crop_box"], b["rois_after"])
        assert a["crease_pixels"] == b["crease_pixels"], f"frame {i} creases"
        assert a["candidates"] == b["candidates"]
        for key in ("centroid", "spread", "network_output", "R_network", "weights_network", "position", "agreement"):
            assert np.allclose(a[key], b[key], atol=1e-6), f"frame {i} {key}"
        fits_a = [a["refine"]["result"], *a["refine"]["ties"], a["refine"]["taken"]]
        fits_b = [b["refine"]["result"], *b["refine"]["ties"], b["refine"]["taken"]]
        assert len(fits_a) == len(fits_b), f"frame {i}: {len(fits_a) - 2} ties, committed {len(fits_b) - 2}"
        for ra, rb in zip(fits_a, fits_b):
            assert (ra.get("accepted"), ra.get("points")) == (rb.get("accepted"), rb.get("points"))
            for key in ("R", "t", "weights", "residual_m"):
                assert np.allclose(ra[key], rb[key], atol=1e-6), f"frame {i} refine {key}"


def test_the_tracker_follows_a_rendered_prop_from_frame_to_frame():
    """The assembled reference: each stage's output is there and the refined pose is close."""
    from vrprop import props
    from vrprop.learn.evaluate import rms_cm, sequence_frames
    from vrprop.synth.camera import Intrinsics
    from vrprop.track.tracker import Tracker
    bundle = props.load(REPO / "samples" / "props" / "box")
    tracker = Tracker(bundle, Intrinsics())
    for i, f in enumerate(sequence_frames(bundle, 8300, 3)):
        p = tracker(f.rgb, f.depth)
        assert p is not None and p.refined is not None and p.refined.accepted
        assert p.network_input.shape == (bundle.input_size, bundle.input_size, 3)
        assert set(tracker.stage_ms) == {"segment", "network", "position", "refine", "agreement"}
        assert 0.5 < p.agreement <= 1.0   # a clear view of the whole prop, fitted
        gt = bundle.model.deformed(f.w) @ f.R.T + f.t
        assert rms_cm(bundle.model.deformed(p.refined.weights) @ p.refined.R.T + p.refined.t, gt) < 0.5
        assert (tracker.previous is not None) == p.refined.accepted
    assert i == 2  # every frame of the three was seen


def test_the_region_followed_changes_only_for_a_clearly_better_agreement():
    from vrprop.track.region import choose
    assert choose([0.2, 0.9, 0.5], None, 0.1) == 1           # no track yet: the best
    assert choose([0.85, 0.9], 0, 0.1) == 0                  # the track's own region, a little worse: kept
    assert choose([0.3, 0.9], 0, 0.1) == 1                   # clearly better elsewhere: switched


def test_the_tie_agreeing_best_is_taken_and_only_when_clearly_better_than_the_choice():
    from vrprop.track.tracker import best_tie
    rated = []

    def agree(tie):
        rated.append(tie)
        return {"a": 0.50, "b": 0.70, "c": 0.60}[tie], f"drawn {tie}"
    bar = lambda tie: 0.15   # noqa: E731
    # Not the first tie that clears the bar (a), but the one agreeing best.
    assert best_tie(0.3, ["a", "b", "c"], agree, bar) == ("b", 0.70, "drawn b")
    assert rated == ["a", "b", "c"]
    assert best_tie(0.6, ["a", "b", "c"], agree, bar) is None    # none 0.15 better than 0.6
    rated.clear()
    assert best_tie(0.9, ["a", "b"], agree, bar) is None and rated == []   # none could agree over 1
    # Each tie its own margin: c, 0.05 better than 0.55, taken at a margin of 0.
    assert best_tie(0.55, ["a", "b", "c"], agree, lambda tie: 0.0 if tie == "c" else 0.15) == ("c", 0.60, "drawn c")


def test_a_tie_continuing_the_track_needs_only_keep_agreement_when_the_depth_turned_the_choice_away():
    """Without a track, or with a choice near the last frame's pose, every tie needs tie_agreement;
    with a choice turned 100 degrees from it, a tie within SAME_POSE_DEG of it needs keep_agreement."""
    from scipy.spatial.transform import Rotation
    from vrprop.track.refine import Refinement
    from vrprop.track.tracker import Tracker, TrackOptions
    options = TrackOptions()
    assert options.keep_agreement < options.tie_agreement
    tracker = Tracker.__new__(Tracker)   # the rule alone: no bundle needed
    tracker.options = options
    turned = lambda deg: Rotation.from_euler("z", deg, degrees=True).as_matrix()   # noqa: E731
    fit = lambda deg: Refinement(turned(deg), np.zeros(3), np.zeros(0, np.float32), 100, 5e-4, True)   # noqa: E731
    tracker.previous = None
    assert tracker._tie_margin(fit(100))(fit(5)) == options.tie_agreement
    tracker.previous = fit(0)
    assert tracker._tie_margin(fit(5))(fit(100)) == options.tie_agreement      # the choice kept the track
    margin = tracker._tie_margin(fit(100))
    assert margin(fit(5)) == options.keep_agreement                             # the tie continues it
    assert margin(fit(50)) == options.tie_agreement                             # another pose again


def test_regions_are_ranked_by_sections_shown_then_size_and_small_specks_are_no_candidates():
    from vrprop.track.region import BACKGROUND, RegionChooser, RegionOptions
    sections = np.full((60, 120), BACKGROUND, np.uint8)
    sections[5:25, 5:25] = 0                 # one section, 400 px
    sections[5:15, 40:60], sections[15:25, 40:60] = 0, 1  # two sections, 400 px: ranked first
    sections[40:50, 5:35] = 1                # one section, 300 px
    sections[40:44, 80:84] = 0               # a speck of 16 px: not worth a fit
    found = RegionChooser(2, RegionOptions(candidates=4)).candidates(sections)
    assert [int((m).sum()) for m in found] == [400, 400, 300]
    assert found[0][10, 50] and found[1][10, 10] and found[2][45, 10]
    assert RegionChooser(2).candidates(np.full((8, 8), BACKGROUND, np.uint8)) == []
    # A search keeps the track's own region (the box it followed last frame) however it ranks.
    one = RegionChooser(2, RegionOptions(candidates=1))
    assert [int(m.sum()) for m in one.candidates(sections)] == [400]
    assert [int(m.sum()) for m in one.candidates(sections, keep=(0, 38, 40, 52))] == [400, 300]
    assert [int(m.sum()) for m in one.candidates(sections, keep=(38, 0, 70, 30))] == [400]   # already there


def test_a_wider_search_adds_the_regions_next_in_rank_and_takes_none_away():
    from vrprop.track.region import BACKGROUND, RegionChooser, RegionOptions
    sections = np.full((60, 120), BACKGROUND, np.uint8)
    sections[5:25, 5:25] = 0                 # one section, 400 px
    sections[5:15, 40:60], sections[15:25, 40:60] = 0, 1  # two sections, 400 px: ranked first
    sections[40:50, 5:35] = 1                # one section, 300 px
    chooser = RegionChooser(2, RegionOptions(candidates=1))
    found, further = chooser.ranked(sections, wider=1)
    assert [int(m.sum()) for m in found] == [400] and found[0][10, 50]        # as without it
    assert [int(m.sum()) for m in further] == [400] and further[0][10, 10]    # the next in rank
    assert [int(m.sum()) for m in chooser.ranked(sections, wider=5)[1]] == [400, 300]   # as many as there are
    assert chooser.ranked(sections)[1] == []
    # The track's own region, which a search keeps, is not a wider one again.
    found, further = chooser.ranked(sections, keep=(0, 38, 40, 52), wider=5)
    assert [int(m.sum()) for m in found] == [400, 300] and [int(m.sum()) for m in further] == [400]


def _stand_in_tracker(monkeypatch):
    """A box tracker whose segmenter and fits are stood in for: search(first, further, held) gives it
    regions whose fits agree as listed (`further` only to a wider search; the track held on region
    `held`, or none), runs one frame that searches the whole frame, and returns what it took (its
    agreement, None when lost) and the agreements of the regions fitted, in the order fitted."""
    from vrprop import props
    from vrprop.synth.camera import Intrinsics
    from vrprop.track.refine import Refinement
    from vrprop.track.segment import Segmentation
    from vrprop.track.tracker import Prediction, Tracker
    tracker = Tracker(props.load(REPO / "samples" / "props" / "box"), Intrinsics())
    frame = np.zeros((40, 100), np.uint8)

    def region(value, wider, i):   # region i, apart from the others, whose fit agrees `value`
        sections = np.full(frame.shape, 255, np.uint8)
        sections[5:15, 5 + 12 * i:15 + 12 * i] = 0
        return Segmentation(sections, np.array([10.0 + 12 * i, 10.0]), 100, 4.0, wider), value

    def search(first, further=(), held=None):
        regions = [region(a, False, i) for i, a in enumerate(first)]
        regions += [region(a, True, len(first) + i) for i, a in enumerate(further)]
        agreement_of = {id(seg.sections): a for seg, a in regions}
        fitted = []
        monkeypatch.setattr(tracker.segmenter, "candidates", lambda rgb, depth, search_all, keep, wider=0:
                            [seg for seg, _ in regions if wider or not seg.wider])

        def fit(rgb, depth, seg, lap):
            fitted.append(agreement_of[id(seg.sections)])
            refined = Refinement(np.eye(3), np.zeros(3), np.zeros(0, np.float32), 100, 0.001, True)
            return Prediction(np.eye(3), np.zeros(0), np.zeros(3), (0, 0, 8), seg.sections, refined,
                              agreement=agreement_of[id(seg.sections)]), seg, None
        monkeypatch.setattr(tracker, "_fit_trimmed", fit)
        tracker._lose()   # the next frame searches the whole frame
        if held is not None:
            tracker.region_mask = regions[held][0].sections != 255
            tracker.region_box = (5 + 12 * held, 5, 15 + 12 * held, 15)
        p = tracker(np.zeros((*frame.shape, 3), np.uint8), np.zeros(frame.shape, np.float32))
        return (p.agreement if p is not None else None), fitted
    return search


def test_an_acquisition_nothing_convinces_fits_the_wider_regions_and_takes_only_a_convincing_one(monkeypatch):
    """The rule alone, each region's fit stood in for by an agreement: the wider regions are fitted
    only when no track is held and the first regions' best agrees less than wider_below, and one is
    taken only when it agrees at least that and switch_margin better."""
    search = _stand_in_tracker(monkeypatch)
    assert search([0.2, 0.1], [0.9, 0.5]) == (0.9, [0.2, 0.1, 0.9])    # lost without them: taken (and trusted)
    assert search([0.4], [0.55]) == (0.4, [0.4, 0.55])     # better, but not convincing: the first's best
    assert search([0.55], [0.62]) == (0.55, [0.55, 0.62])  # convincing, but not clearly better
    assert search([0.2], [0.5]) == (None, [0.2, 0.5])      # nothing convincing anywhere: lost
    assert search([0.65], [0.95]) == (0.65, [0.65])        # the first convinced: no wider fits
    assert search([0.2], [0.9], held=0)[1] == [0.2]        # a track held: no wider search


def test_a_search_fits_the_region_followed_first_and_ends_at_the_first_fit_it_trusts(monkeypatch):
    """A search fits the region the track follows first, then the other candidates in rank, and
    ends at the first fit agreeing trusted_above (0.6; an acquisition, with no track held, at
    settled_above, 0.8); a region other than the one followed takes the track only on a fit
    agreeing switch_margin better."""
    search = _stand_in_tracker(monkeypatch)
    assert search([0.5, 0.9, 0.7], held=2) == (0.7, [0.7])                   # trusted: nothing else fitted
    assert search([0.5, 0.9, 0.95, 0.55], held=3) == (0.9, [0.55, 0.5, 0.9])  # not: the others until one is
    assert search([0.5, 0.6, 0.55], held=2) == (0.55, [0.55, 0.5, 0.6])      # ... which is not clearly better
    assert search([0.3, 0.85, 0.9]) == (0.85, [0.3, 0.85])                   # no track held: at 0.8
    assert search([0.3, 0.7, 0.9]) == (0.9, [0.3, 0.7, 0.9])


def test_a_prop_is_followed_and_not_another_wearing_its_colours():
    """The pizza wears every colour of the box: the box's tracker must stay on the box (and the
    pizza's on the pizza) in an egocentric scene where colour and depth rules alone chose the pizza.
    No fit is trusted (trusted_above and settled_above over 1), so every candidate is fitted and
    the choice is tested."""
    from vrprop import props
    from vrprop.learn.egocentric import camera_from_world, score
    from vrprop.synth.camera import Intrinsics
    from vrprop.synth.sequence import SequenceConfig, render_frames
    from vrprop.track.tracker import TrackOptions, Tracker
    bundles = [props.load(REPO / "samples" / "props" / n) for n in ("box", "pizza")]
    doubting = TrackOptions(trusted_above=1.01, settled_above=1.01)
    trackers = [Tracker(b, Intrinsics(), options=doubting) for b in bundles]
    scored = []
    for f in render_frames(bundles, SequenceConfig(frames=2, seed=6000)):
        for b, tracker, inst in zip(bundles, trackers, f.props, strict=True):
            p = tracker(f.rendered.color, f.rendered.depth)
            pose = (p.refined.R, p.refined.t, p.refined.weights) if p is not None and p.refined is not None else None
            s = score(b, pose, camera_from_world(f.T_world_camera, inst.pose), inst.weights)
            assert s.tracked and not s.wrong_target and s.rms_cm < 1.0, (b.name, f.index, s)
            scored.append((f.index, b.name, p.candidates))
    assert [(i, name) for i, name, _ in scored] == [(0, "box"), (0, "pizza"), (1, "box"), (1, "pizza")]
    assert scored[0][2] >= 2   # the box's first frame: the pizza was a candidate, and was turned down


def test_agreement_counts_what_the_pose_leaves_unexplained_near_it_and_mislabelled_pixels():
    from vrprop.track.agreement import overlap_and_labels
    from vrprop.track.region import BACKGROUND
    drawn = np.full((60, 100), BACKGROUND, np.uint8)
    drawn[10:30, 10:20], drawn[10:30, 20:30] = 0, 1            # the pose shows section 0 left, 1 right
    assert overlap_and_labels(drawn.copy(), drawn) == (1.0, 1.0)
    far = drawn.copy()
    far[40:60, 70:100] = 0                                     # clutter the region merged with, far off
    assert overlap_and_labels(far, drawn) == (1.0, 1.0)
    near = drawn.copy()
    near[10:30, 30:34] = 1                                     # the same colour right beside the silhouette
    overlap, _ = overlap_and_labels(near, drawn)
    assert overlap == pytest.approx(400 / 480)
    swapped = drawn.copy()
    swapped[10:30, 10:20] = 1                                  # the right colours in the wrong places
    assert overlap_and_labels(swapped, drawn) == (1.0, 0.5)
    at_edge = np.full((60, 100), BACKGROUND, np.uint8)
    at_edge[40:60, 0:10] = 0                                   # a pose at the frame's corner...
    region_at_edge = at_edge.copy()
    region_at_edge[40:60, 10:14] = 0                           # ...the same colour beside it
    assert overlap_and_labels(region_at_edge, at_edge)[0] == pytest.approx(200 / 280)


def test_silhouette_pixels_hidden_by_something_nearer_do_not_count_against_the_pose():
    """A pose 0.5 m away whose silhouette's right half is unsegmented: covered by fingers 3 cm in
    front, that half is hidden and the overlap is whole; at the prop's own depth (within the
    margin), behind it, or without depth, it counts against the pose as before."""
    from vrprop.track.agreement import OCCLUDER_MARGIN_M, hidden, overlap_and_labels
    from vrprop.track.region import BACKGROUND
    drawn = np.full((60, 100), BACKGROUND, np.uint8)
    drawn[10:30, 10:30] = 0
    drawn_depth = np.where(drawn != BACKGROUND, 0.5, 0).astype(np.float32)
    sections = drawn.copy()
    sections[:, 20:] = BACKGROUND                              # the region: the left half only
    for in_front, is_hidden in ((0.03, True), (OCCLUDER_MARGIN_M / 2, False), (-0.03, False)):
        depth = np.full((60, 100), 0.5 - in_front, np.float32)
        depth[sections != BACKGROUND] = 0.5
        hidden_px = hidden(sections, drawn, drawn_depth, depth)
        assert int(hidden_px.sum()) == (200 if is_hidden else 0), in_front
        overlap, _ = overlap_and_labels(sections, drawn, hidden_px=hidden_px)
        assert overlap == (1.0 if is_hidden else 0.5), in_front
    assert not hidden(sections, drawn, drawn_depth, np.zeros((60, 100), np.float32)).any()


def test_silhouette_pixels_the_camera_sees_past_count_several_times_against_the_pose():
    """The same pose with its right half unsegmented: where the depth there lies 3 cm behind the
    mesh (the table seen where the pose draws the prop), those 200 pixels count SEEN_THROUGH_WEIGHT
    times; within the margin (a shadowed face), in front of it (hidden) or without depth, once or not at all."""
    from vrprop.track.agreement import OCCLUDER_MARGIN_M, SEEN_THROUGH_WEIGHT, overlap_and_labels, seen_through
    from vrprop.track.region import BACKGROUND
    drawn = np.full((60, 100), BACKGROUND, np.uint8)
    drawn[10:30, 10:30] = 0
    drawn_depth = np.where(drawn != BACKGROUND, 0.5, 0).astype(np.float32)
    sections = drawn.copy()
    sections[:, 20:] = BACKGROUND
    for behind, through in ((0.03, 200), (OCCLUDER_MARGIN_M / 2, 0), (-0.03, 0)):
        depth = np.full((60, 100), 0.5 + behind, np.float32)
        depth[sections != BACKGROUND] = 0.5
        through_px = seen_through(sections, drawn, drawn_depth, depth)
        assert int(through_px.sum()) == through, behind
        overlap, _ = overlap_and_labels(sections, drawn, seen_through_px=through_px)
        assert overlap == pytest.approx(200 / (400 + (SEEN_THROUGH_WEIGHT - 1) * through)), behind
    assert SEEN_THROUGH_WEIGHT > 1
    assert not seen_through(sections, drawn, drawn_depth, np.zeros((60, 100), np.float32)).any()


def test_a_block_in_front_of_the_prop_is_parted_from_it_by_depth():
    from vrprop.track.region import BACKGROUND, RegionChooser
    sections = np.full((80, 120), BACKGROUND, np.uint8)
    depth = np.full((80, 120), 1.0, np.float32)                # a wall far behind
    sections[20:50, 20:50], sections[20:50, 50:60] = 0, 1      # the prop at 0.50 m: two sections
    depth[20:50, 20:60] = 0.50
    sections[20:50, 60:90] = 1                                 # a block of its colour 5 cm nearer, touching it
    depth[20:50, 60:90] = 0.45
    chooser = RegionChooser(2, radius=0.2, focal_px=600.0)
    found = chooser.candidates(sections, depth)
    assert [int(m.sum()) for m in found] == [2100, 1200, 900]  # the whole, then its parts: the prop, the block
    assert found[1][30, 30] and not found[1][30, 75] and found[2][30, 75]


def test_a_region_too_large_for_the_prop_gives_prop_sized_parts_and_a_fit_trims_them():
    """A block of the prop's colour resting against it at its own depth: no depth step parts them,
    the merged region is too large for the prop, and its parts around each one-colour patch are
    candidates (the one around the prop's other colour holds the whole prop). The same scene as
    native_plugin/tests/stages/region_test.cpp."""
    from vrprop.track.agreement import near_silhouette
    from vrprop.track.region import BACKGROUND, RegionChooser, trim
    sections = np.full((80, 360), BACKGROUND, np.uint8)
    depth = np.full((80, 360), 1.0, np.float32)                # a wall far behind
    sections[20:50, 20:50], sections[20:50, 50:60] = 0, 1      # the prop at 0.50 m: two sections, 1200 px
    sections[20:50, 60:310] = 1                                # a long block of its colour against it
    depth[20:50, 20:310] = 0.50
    found = RegionChooser(2, radius=0.04, focal_px=600.0).candidates(sections, depth)
    assert [int(m.sum()) for m in found] == [8700, 2604, 4278]  # every region too large: the merged one stays
    assert [int(m[20:50, 20:60].sum()) for m in found] == [1200, 1200, 0]
    assert not found[1][:, 107:].any() and not found[2][:, :108].any()
    drawn = np.full_like(sections, BACKGROUND)
    drawn[20:50, 20:60] = sections[20:50, 20:60]               # the prop's fitted silhouette
    kept = trim(np.where(found[1], sections, BACKGROUND), near_silhouette(drawn))
    assert int((kept != BACKGROUND).sum()) == 1200 + 8 * 30    # the prop and the block's first 8 columns


def test_a_compact_region_with_more_pixels_than_the_prop_could_show_at_its_depth_is_too_large():
    """A square of two sections whose spread the prop's radius allows, but whose pixels exceed the
    disc of that radius at its depth (7238 px at 0.5 m) by over area_margin: a box-sized block of
    the prop's colours merged with it. Too large, it gives prop-sized parts; a smaller square does
    not. The same scene as native_plugin/tests/stages/region_test.cpp."""
    from vrprop.track.region import BACKGROUND, RegionChooser
    counts = {}
    for side in (90, 110):                                    # RMS spread 37 and 45 px, both under 60
        sections = np.full((160, 200), BACKGROUND, np.uint8)
        depth = np.full((160, 200), 1.0, np.float32)          # a wall far behind
        sections[20:20 + side, 20:20 + side // 2], sections[20:20 + side, 20 + side // 2:20 + side] = 0, 1
        depth[20:20 + side, 20:20 + side] = 0.5
        found = RegionChooser(2, radius=0.04, focal_px=600.0).candidates(sections, depth)
        counts[side] = [int(m.sum()) for m in found]
    assert counts == {90: [8100], 110: [12100, 10142, 10142]}   # 8100 <= 1.25 x 7238 < 12100


def test_a_block_face_of_the_props_colour_meeting_it_at_a_crease_is_left_out_of_its_part():
    """A block's face of the prop's colour touching the prop at its own depth where they meet, but
    turning away from the camera (67 degrees): no depth step parts them and the merged region is
    not too large for the prop. The crease parts the colour into two patches, a colour shown twice
    parts the region, and the part around the prop grows into the prop's other colour only. Without
    the principal point, creases are not sought. The same scene as
    native_plugin/tests/stages/region_test.cpp."""
    from vrprop.track.region import BACKGROUND, RegionChooser, RegionOptions, creases
    sections = np.full((120, 200), BACKGROUND, np.uint8)
    depth = np.full((120, 200), 1.0, np.float32)                    # a wall far behind
    sections[30:90, 40:70], sections[30:90, 70:100] = 0, 1         # the prop at 0.50 m, facing the camera
    sections[30:90, 100:140] = 1                                   # the block's face, 2 mm further each pixel
    depth[30:90, 40:100] = 0.5
    depth[30:90, 100:140] = 0.5 + 0.002 * np.arange(40, dtype=np.float32)
    marked = creases(depth, 600.0, (100.0, 60.0), RegionOptions())
    assert list(np.nonzero(marked[60, 90:110])[0] + 90) == [95, 96, 97, 98, 99, 100, 101]
    assert not marked[60, 60:90].any() and not marked[60, 110:130].any()   # each surface is flat
    plain = RegionChooser(2, radius=0.04, focal_px=600.0).candidates(sections, depth)
    assert [int(m.sum()) for m in plain] == [6000]
    found = RegionChooser(2, radius=0.04, focal_px=600.0, centre=(100.0, 60.0)).candidates(sections, depth)
    assert [int(m.sum()) for m in found] == [6000, 3662, 2288, 2288]
    prop, block = found[1][30:90, 40:100], found[1][30:90, 100:140]
    assert (int(prop.sum()), int(block.sum())) == (3492, 170)            # the block's pixels on creases only
    assert not found[1][:, 105:].any()


def test_a_section_not_seen_last_frame_is_sought_around_the_prop_not_across_the_frame():
    """Two of the box's six faces seen (40 x 40 px): those two are sought around themselves, the
    other four around the whole prop, grown by half its size and 8 px; nothing is sought across
    the frame until the prop is lost. The same scene as native_plugin/tests/stages/segment_test.cpp."""
    from vrprop import props
    from vrprop.track.region import BACKGROUND
    from vrprop.track.segment import Segmenter
    segmenter = Segmenter(props.load(REPO / "samples" / "props" / "box"), focal_px=600.0)
    sections = np.full((480, 848), BACKGROUND, np.uint8)
    sections[200:240, 400:420], sections[200:240, 420:440] = 0, 1
    segmenter.follow(segmenter.segmentation(sections))
    assert segmenter.rois[0] == (382, 172, 438, 268)
    assert segmenter.rois[2:] == [(372, 172, 468, 268)] * 4
    segmenter.follow(None)
    assert segmenter.rois == [None] * 6


def test_the_flip_search_runs_only_above_its_cost_gate(monkeypatch):
    from vrprop import props
    from vrprop.learn.evaluate import sequence_frames
    from vrprop.synth.camera import Intrinsics
    from vrprop.track.refine import DepthRefiner, RefineOptions
    from vrprop.track.segment import Segmenter
    bundle, k = props.load(REPO / "samples" / "props" / "box"), Intrinsics()
    f = next(sequence_frames(bundle, 8300, 1))
    seg = Segmenter(bundle, focal_px=k.fx)(f.rgb, f.depth)
    calls = []
    original = DepthRefiner._fit
    monkeypatch.setattr(DepthRefiner, "_fit", lambda self, *a: calls.append(1) or original(self, *a))
    for gate in (0.0, 1.0):   # always; never (no fit costs a metre)
        calls.clear()
        DepthRefiner(bundle.model, k, RefineOptions(turns_when_cost_above=gate))(seg.sections, f.depth, f.R, f.t, f.w)
        counted = len(calls)
        if gate == 0.0:
            always = counted
    assert counted < always


# ---- the temporal stage ----

def _measured(x: float, angle: float = 0.0, weights=(0.2,)):
    from scipy.spatial.transform import Rotation
    from vrprop.track.temporal import Measurement
    return Measurement(Rotation.from_rotvec([0, 0, angle]).as_matrix(), np.array([x, 0, 0.5]), np.array(weights), 0.8)


def test_golden_temporal_data_is_what_the_reference_computes_today(tmp_path):
    from vrprop.track.golden import TEMPORAL_OUT, export_temporal
    fresh = json.loads(export_temporal(tmp_path / "golden.json").read_text())
    assert _differences(fresh, json.loads(TEMPORAL_OUT.read_text())) == []
    states = {c: [o["state"] for o in case["outputs"]] for c, case in fresh["cases"].items()}
    assert "predicted" in states["paper_window"] and "lost" in states["paper_window"]  # the golden data holds both rules
    assert "predicted" not in states["none"]


def test_the_papers_window_averages_the_current_and_previous_two_measurements():
    from vrprop.track.temporal import Temporal, TemporalOptions
    t = Temporal(TemporalOptions(window=3))
    t(_measured(0.0, 0.0), 0.0)
    t(_measured(0.3, 0.3), 0.1)
    s = t(_measured(0.6, 0.6), 0.2)
    assert s.state == "tracking" and s.t[0] == pytest.approx(0.3)
    assert 2 * np.arctan2(s.q[2], s.q[3]) == pytest.approx(0.3, abs=1e-9)
    assert t(_measured(0.9, 0.9), 0.3).t[0] == pytest.approx(0.6)   # the first has left the window


def test_a_missing_prop_is_predicted_then_lost_and_comes_back_without_its_past():
    from vrprop.track.temporal import Temporal, TemporalOptions
    t = Temporal(TemporalOptions(window=3, predict_frames=2))
    t(_measured(0.1), 0.0)
    t(_measured(0.2), 0.1)
    held = t(None, 0.2)
    assert held.state == "predicted" and held.t[0] == pytest.approx(0.15) and held.confidence == 0.8
    assert t(None, 0.3).state == "predicted"
    lost = t(None, 0.4)
    assert lost.state == "lost" and lost.confidence == 0
    assert t(_measured(0.9), 0.5).t[0] == pytest.approx(0.9)


def test_one_euro_holds_a_still_prop_and_follows_a_step_smoothly():
    from vrprop.track.temporal import Temporal, TemporalOptions
    t = Temporal(TemporalOptions(one_euro=True, min_cutoff_hz=1.0, beta=0.0))
    for i in range(30):
        s = t(_measured(0.1), i / 30)
    assert s.t[0] == pytest.approx(0.1)
    xs = [t(_measured(0.2), i / 30).t[0] for i in range(30, 36)]
    assert all(0.1 < x < 0.2 for x in xs) and xs == sorted(xs)


def test_temporal_options_are_checked():
    from vrprop.track.temporal import Temporal, TemporalOptions
    with pytest.raises(ValueError, match="window"):
        Temporal(TemporalOptions(window=0))
    with pytest.raises(ValueError, match="One-Euro"):
        Temporal(TemporalOptions(one_euro=True, min_cutoff_hz=0))


def _differences(fresh, committed, path="", tolerance=1e-12) -> list:
    """Where two JSON documents differ: numbers beyond `tolerance` (the last bit of a float moves with
    the numpy build and the CPU), anything else at all."""
    if isinstance(fresh, dict) and isinstance(committed, dict):
        if fresh.keys() != committed.keys():
            return [(path, sorted(fresh), sorted(committed))]
        return [d for k in fresh for d in _differences(fresh[k], committed[k], f"{path}/{k}", tolerance)]
    if isinstance(fresh, list) and isinstance(committed, list):
        if len(fresh) != len(committed):
            return [(path, len(fresh), len(committed))]
        return [d for i, (a, b) in enumerate(zip(fresh, committed)) for d in _differences(a, b, f"{path}[{i}]", tolerance)]
    numbers = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (fresh, committed))
    if numbers and abs(fresh - committed) <= tolerance:
        return []
    return [] if fresh == committed else [(path, fresh, committed)]
