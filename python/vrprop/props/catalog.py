"""The four props of the paper, modelled procedurally at real size (metres).

Each has brightly coloured sections placed so that no rotation maps the prop onto itself with the
same colours (paper §4): the network must be able to tell every orientation apart.
"""
from __future__ import annotations

import numpy as np

from .mesh_builder import MeshBuilder
from .model import PropModel, Section

RED = (0.90, 0.08, 0.08)
GREEN = (0.10, 0.75, 0.20)
BLUE = (0.10, 0.30, 0.95)
YELLOW = (0.95, 0.85, 0.10)
MAGENTA = (0.85, 0.10, 0.80)
ORANGE = (1.00, 0.45, 0.00)
CYAN = (0.10, 0.80, 0.85)


def _centered(builder: MeshBuilder):
    v, f, s = builder.build()
    v -= (v.max(0) + v.min(0)) / 2
    return v, f, s


def box() -> PropModel:
    """8 x 6 x 4 cm box, rigid, each face its own colour (hues 40-70 degrees apart): no symmetry
    survives, and flattening keeps every edge (with a colour shared by two faces, their common edge
    vanishes from the network's input)."""
    b = MeshBuilder()
    # faces +x, -x, +y, -y, +z, -z
    b.box((0.08, 0.06, 0.04), sections=(0, 1, 2, 3, 4, 5), n=(4, 3, 2))
    v, f, s = _centered(b)
    return PropModel("box", v, f, s, [Section("red", RED), Section("cyan", CYAN), Section("green", GREEN),
                                      Section("magenta", MAGENTA), Section("blue", BLUE), Section("yellow", YELLOW)])


def cup() -> PropModel:
    """9 cm tall tapered cup with a handle, rigid: blue outside, yellow inside and rim, red handle."""
    h, r_bottom, r_top, wall, floor = 0.09, 0.034, 0.042, 0.004, 0.006
    b = MeshBuilder()
    tau = 2 * np.pi

    def wall_surface(offset, z0=0.0):
        def f(u, v):  # u: angle 0-1, v: height 0-1
            z = z0 + v * (h - z0)
            r = r_bottom + (r_top - r_bottom) * (z / h) - offset
            return np.stack([r * np.cos(tau * u), r * np.sin(tau * u), z], -1)
        return f

    b.patch(wall_surface(0.0), 48, 12, 0)                      # outer wall
    b.patch(wall_surface(wall, floor), 48, 12, 1, flip=True)   # inner wall
    b.patch(lambda u, v: np.stack([(r_top - wall * v) * np.cos(tau * u), (r_top - wall * v) * np.sin(tau * u),
                                   np.full_like(u, h)], -1), 48, 1, 1)  # rim
    b.patch(lambda u, v: np.stack([r_bottom * v * np.cos(tau * u), r_bottom * v * np.sin(tau * u),
                                   np.zeros_like(u)], -1), 48, 4, 0)  # bottom
    r_floor = r_bottom + (r_top - r_bottom) * floor / h - wall
    b.patch(lambda u, v: np.stack([r_floor * v * np.cos(tau * u), r_floor * v * np.sin(tau * u),
                                   np.full_like(u, floor)], -1), 48, 4, 1, flip=True)  # inside floor
    # Handle: a half torus in the xz plane on the +x side.
    R, r, zc = 0.024, 0.0055, 0.048
    x0 = r_bottom + (r_top - r_bottom) * (zc / h) - 0.002

    def handle(u, v):  # u: along the handle (-90..90 deg), v: around the tube
        a, t = np.pi * (u - 0.5), tau * v
        cx, cz = x0 + R * np.cos(a), zc + R * np.sin(a)
        return np.stack([cx + r * np.cos(t) * np.cos(a), r * np.sin(t), cz + r * np.cos(t) * np.sin(a)], -1)

    b.patch(handle, 24, 12, 2, flip=True)
    v, f, s = _centered(b)
    return PropModel("cup", v, f, s, [Section("outside", BLUE), Section("inside", YELLOW), Section("handle", RED)])


def pizza() -> PropModel:
    """A 16 cm foam pizza slice, 1.2 cm thick: yellow cheese, red crust, green base, and its two
    straight edges blue (left, looking from the tip to the crust, cheese up) and magenta (right).

    The edges tell a slice seen edge-on from one side from one seen from the other: with both
    green, an edge-on slice was a green bar either way round (63 of the 76 evaluation frames an
    earlier model got > 45 degrees wrong were turned about the slice's long axis).

    Blend shapes: `fold` (the two halves fold up along the long axis, as when held) and `droop`
    (the tip sags).
    """
    length, half_angle, t = 0.16, np.radians(22), 0.012
    crust_start = 0.86
    b = MeshBuilder()

    def plate(z, r0, r1):
        def f(u, v):  # u: radius fraction, v: angle fraction
            r = length * (r0 + (r1 - r0) * u)
            a = half_angle * (2 * v - 1)
            return np.stack([r * np.cos(a), r * np.sin(a), np.full_like(u, z)], -1)
        return f

    b.patch(plate(t / 2, 0, crust_start), 16, 10, 0)        # cheese top
    b.patch(plate(t / 2, crust_start, 1), 3, 10, 1)         # crust top
    b.patch(plate(-t / 2, 0, 1), 18, 10, 2, flip=True)                            # base
    b.patch(lambda u, v: np.stack([length * np.cos(half_angle * (2 * u - 1)), length * np.sin(half_angle * (2 * u - 1)),
                                   (v - 0.5) * t], -1), 10, 2, 1)  # crust rim
    for side, section in ((-1, 3), (1, 4)):  # straight side walls: right (-y) magenta, left (+y) blue
        a = side * half_angle
        b.patch(lambda u, v, a=a: np.stack([length * u * np.cos(a), length * u * np.sin(a), (v - 0.5) * t], -1),
                18, 2, section, flip=side > 0)
    v, f, s = b.build()
    v -= (v.max(0) + v.min(0)) / 2
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    # fold: each half turns 55 degrees about the long axis (x), up.
    phi = np.radians(55) * np.sign(y)
    fold = np.stack([x, y * np.cos(phi) - z * np.sin(phi), y * np.sin(phi) + z * np.cos(phi)], -1) - v
    # droop: the tip (smallest x) sags 4 cm, quadratically along the length.
    u = (x - x.min()) / (x.max() - x.min())
    droop = np.zeros_like(v)
    droop[:, 2] = -0.04 * (1 - u) ** 2
    return PropModel("pizza", v, f, s, [Section("cheese", YELLOW), Section("crust", RED), Section("base", GREEN),
                                        Section("right_edge", MAGENTA), Section("left_edge", BLUE)],
                     ["fold", "droop"], np.stack([fold, droop]).astype(np.float32))


def sponge() -> PropModel:
    """A 10 x 7 x 3 cm kitchen sponge: yellow top, green scouring side, magenta end cap, cyan sides (so
    that the top's outline, and how it bends, shows against the sides), and a stripe across the far
    end of the top (red) and of the scourer (blue).

    The stripes break the half turn about the thickness axis, which the cap alone breaks only when
    an end is in view: seen from above or below the sponge looked the same both ways round (32 of the
    44 evaluation frames an unstriped model got > 45 degrees wrong were that half turn).

    Blend shapes: `bend` (both ends curl up by 2.5 cm) and `squeeze` (pinched to 40 % thickness in
    the middle, bulging a little sideways).
    """
    L, W, T = 0.10, 0.07, 0.03
    b = MeshBuilder()
    # faces +x, -x, +y, -y, +z, -z: the magenta cap on +x, the stripes on the -x quarter of top and scourer
    b.box((L, W, T), sections=(2, 3, 3, 3, 0, 1), n=(20, 14, 6), bands={4: (0.25, 4), 5: (0.25, 5)})
    v, f, s = _centered(b)
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    bend = np.zeros_like(v)
    bend[:, 2] = 0.025 * (x / (L / 2)) ** 2
    pinch = np.exp(-(x / 0.03) ** 2)
    squeeze = np.stack([np.zeros_like(x), 0.12 * y * pinch, -0.6 * z * pinch], -1)
    return PropModel("sponge", v, f, s, [Section("top", YELLOW), Section("scourer", GREEN), Section("cap", MAGENTA),
                                         Section("sides", CYAN), Section("top_stripe", RED), Section("scourer_stripe", BLUE)],
                     ["bend", "squeeze"], np.stack([bend, squeeze]).astype(np.float32))


PROPS = {"box": box, "cup": cup, "pizza": pizza, "sponge": sponge}


def build(name: str) -> PropModel:
    try:
        return PROPS[name]()
    except KeyError:
        raise ValueError(f"unknown prop {name!r}; the catalog has {', '.join(PROPS)}") from None
