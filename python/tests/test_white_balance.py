"""White balance from the board's paper (track/white_balance.py): gains that undo a camera's colour cast."""
import numpy as np

from vrprop.synth.camera import Intrinsics
from vrprop.track.localisation import BoardSpec, marker_corners_world
from vrprop.track.white_balance import (MIN_SAMPLES, WhiteBalance, apply_gains, gain_tables, gains_from_white,
                                        paper_points)

K = Intrinsics()


def looking_down(distance=0.5) -> np.ndarray:
    """T_world_camera of a camera `distance` above the board centre, looking down at it (world z into the board)."""
    T = np.eye(4)
    T[2, 3] = -distance
    return T


def board_image(board: BoardSpec, paper_rgb, T_world_camera, background=(40, 90, 160)) -> np.ndarray:
    """Every pixel that sees the board's marker area is paper; the rest is background."""
    img = np.zeros((K.height, K.width, 3), np.uint8)
    img[:] = background
    w, h = board.size_m
    corners = np.array([[-w / 2, -h / 2, 0], [w / 2, h / 2, 0]])
    T_cw = np.linalg.inv(T_world_camera)
    pc = corners @ T_cw[:3, :3].T + T_cw[:3, 3]
    u = K.fx * pc[:, 0] / pc[:, 2] + K.cx
    v = K.fy * pc[:, 1] / pc[:, 2] + K.cy
    img[int(v.min()):int(v.max()) + 1, int(u.min()):int(u.max()) + 1] = paper_rgb
    return img


def test_paper_points_lie_in_the_gaps_between_markers():
    board = BoardSpec()
    points = paper_points(board)
    assert len(points) == (board.markers_x - 1) * board.markers_y + board.markers_x * (board.markers_y - 1)
    for p in points:
        for marker in range(board.marker_count):
            c = marker_corners_world(board, board.first_marker_id + marker)
            inside = c[0, 0] <= p[0] <= c[1, 0] and c[0, 1] <= p[1] <= c[2, 1]
            assert not inside, f"{p} lies on marker {marker}"
        assert abs(p[0]) < board.size_m[0] / 2 and abs(p[1]) < board.size_m[1] / 2 and p[2] == 0


def test_a_colour_cast_on_the_paper_is_undone_and_brightness_kept():
    balance = WhiteBalance(BoardSpec(), K)
    paper = np.array([200.0, 180.0, 230.0])
    rgb = board_image(BoardSpec(), paper.astype(np.uint8), looking_down())
    e = balance.measure(rgb, looking_down())
    assert e.measured and e.samples == len(paper_points(BoardSpec()))
    assert np.allclose(e.gains, paper.mean() / paper)
    balanced = balance.apply(rgb)
    centre = balanced[K.height // 2, K.width // 2].astype(float)
    assert np.ptp(centre) <= 1 and abs(centre.mean() - paper.mean()) <= 1, "the paper comes out grey at its own level"


def test_without_the_board_this_frame_or_with_too_few_points_the_last_gains_stay():
    balance = WhiteBalance(BoardSpec(), K)
    rgb = board_image(BoardSpec(), (200, 180, 230), looking_down())
    first = balance.measure(rgb, looking_down()).gains
    e = balance.measure(rgb, None)
    assert not e.measured and np.array_equal(e.gains, first)
    far_away = looking_down()
    far_away[0, 3] = 5.0   # the board out of view
    e = balance.measure(rgb, far_away)
    assert not e.measured and e.samples < MIN_SAMPLES and np.array_equal(e.gains, first)


def test_no_usable_white_is_refused():
    assert gains_from_white(np.array([30.0, 200, 200])) is None, "too dark"
    assert gains_from_white(np.array([60.0, 250, 250])) is None, "a channel would need over 2x"
    assert np.allclose(gains_from_white(np.array([100.0, 100, 100])), 1)


def test_the_tables_round_half_to_even_and_clip_as_the_native_stage():
    t = gain_tables(np.array([1.5, 0.5, 3.0]))
    assert t.shape == (3, 256) and t.dtype == np.uint8
    assert t[0, 1] == 2 and t[0, 3] == 4 and t[1, 5] == 2 and t[1, 7] == 4, "1.5 -> 2, 4.5 -> 4, 2.5 -> 2, 3.5 -> 4"
    assert t[2, 200] == 255
    rgb = np.arange(256, dtype=np.uint8).repeat(3).reshape(1, 256, 3)
    assert np.array_equal(apply_gains(rgb, np.array([1.5, 0.5, 3.0]))[0].T, t)
    assert apply_gains(rgb, np.ones(3)) is rgb, "no gains: the frame itself, no copy"
