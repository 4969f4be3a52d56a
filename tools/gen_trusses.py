#!/usr/bin/env python3
"""Generates the two shipped lattice-truss worlds of trussclimb in nodes/members form.

  worlds/tower-6d.toml   a transmission-tower segment (four round legs on a square plan that
                         tapers slightly, square horizontal struts at every panel level, one
                         square diagonal per panel and face in a zig-zag, a square plan brace
                         across the inside at every level), for Climbot-6D;
  worlds/bridge-5d.toml  a Pratt bridge-truss segment (two planar trusses with round chords,
                         square verticals and diagonals, joined by square floor beams, top
                         lateral struts and a zig-zag of bottom lateral braces), for Climbot-5D.

Every member runs from node to node (the legs and chords are split at every panel node);
no two braces cross. A square member is rolled so that one of its faces looks out of the
truss face it lies in (its face normal is the outward normal of that face). Footholds are
given by member, t and the world direction the grasp z axis should take (from the pole
into the robot, out of the truss); gamma_deg is solved from it (R = Rz(a) Ry(b) Rx(gamma),
eq. 3, docs/world-format.md), as in tools/gen_worlds.py. Each shipped world has a start
state S_A (held by g1), S_B (held by g2), a target and one step S1 (base S_A, S_B moves to
the target), for the `trussclimb verify worlds/` gate.

Usage:
  python3 tools/gen_trusses.py
      writes worlds/tower-6d.toml and worlds/bridge-5d.toml (deterministic).
  python3 tools/gen_trusses.py --tower --panels 4 --panel-height 0.7 --seed 3 --out /tmp/t.toml
  python3 tools/gen_trusses.py --bridge --panels 6 --panel-length 0.8 --seed 5 --out /tmp/b.toml
      writes one truss with other parameters; --seed N varies every panel size by up to
      +-15 %, draws every member size from 40-70 mm and turns every square member's roll by
      a multiple of 90 deg plus up to +-10 deg (seeded, so the same N gives the same file).
      With --seed the footholds and the step are left out (use `trussclimb grips` to find
      footholds on such a truss); --footholds keeps them (they may then be infeasible).

From Python: `tower(...)` and `bridge(...)` return the world's TOML text; `write(path,
text)` writes it atomically.

Numbers are written with 9 decimals; every file is written to a temporary file beside it
and moved into place (os.replace), so a failed run leaves the old file.
"""
import argparse
import math
import os
import random
import sys
import tempfile
import textwrap

# The vector helpers and eq. 3's γ solver of the shipped paper worlds' generator.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from gen_worlds import add, dot, norm, ry, rz, scale, sub, unit  # noqa: E402
from gen_worlds import gamma_for as gamma_for_rad  # noqa: E402


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def gamma_for(n, approach):
    """gamma (deg) that turns the z axis of eq. 3's frame for pole direction n closest to
    `approach`. The same gamma, as a pole's roll_deg, turns a square section's z face
    normal onto `approach`."""
    return math.degrees(gamma_for_rad(unit(n), approach))


def num(x):
    """A number with 9 decimals (never "-0.000000000")."""
    s = f"{x:.9f}"
    return "0.000000000" if s == "-0.000000000" else s


def vec(v):
    return "[" + ", ".join(num(x) for x in v) + "]"


# ---------------------------------------------------------------------------- a world


class Truss:
    """Nodes, members, footholds and steps of one world, written in the world format."""

    def __init__(self, rng=None):
        self.nodes = {}  # id -> point, in insertion order
        self.members = []  # (id, from, to, shape, size, roll_deg or None)
        self.kinds = {}  # id prefix -> number of members, in order
        self.footholds = []  # (id, member, t, gamma_deg)
        self.steps = []  # (id, base, from, to)
        self.rng = rng

    def node(self, nid, p):
        if nid in self.nodes:
            raise ValueError(f"node {nid} twice")
        self.nodes[nid] = list(p)

    def axis(self, mid):
        for m in self.members:
            if m[0] == mid:
                a, b = self.nodes[m[1]], self.nodes[m[2]]
                return a, sub(b, a)
        raise KeyError(mid)

    def size(self, nominal):
        """The member size: nominal, or 40-70 mm when randomised."""
        return self.rng.uniform(0.04, 0.07) if self.rng else nominal

    def count(self, kind):
        self.kinds[kind] = self.kinds.get(kind, 0) + 1

    def cylinder(self, kind, mid, a, b, size):
        self.count(kind)
        self.members.append((mid, a, b, "cylinder", self.size(size), None))

    def square(self, kind, mid, a, b, size, outward):
        """A square member from node a to node b with one face normal along `outward` (which
        need not be exactly normal to the axis: its part normal to the axis counts)."""
        self.count(kind)
        n = sub(self.nodes[b], self.nodes[a])
        roll = gamma_for(n, outward) % 90.0
        if self.rng:
            roll += 90.0 * self.rng.randrange(4) + self.rng.uniform(-10.0, 10.0)
        self.members.append((mid, a, b, "square", self.size(size), roll))

    def foothold(self, fid, mid, t, approach):
        p0, d = self.axis(mid)
        if not 0.0 < t < norm(d):
            raise ValueError(f"foothold {fid}: t = {t:.3f} m is off member {mid} (length"
                             f" {norm(d):.3f} m): the panels are too short for the footholds")
        self.footholds.append((fid, mid, t, gamma_for(d, approach)))

    def check(self):
        """Members join distinct existing nodes, no two are the same segment."""
        seen = {}
        for mid, a, b, *_ in self.members:
            if a not in self.nodes or b not in self.nodes or a == b:
                raise ValueError(f"member {mid}: bad nodes {a}, {b}")
            key = tuple(sorted((a, b)))
            if key in seen:
                raise ValueError(f"member {mid} coincides with {seen[key]}")
            seen[key] = mid

    def toml(self, name, robot, comment):
        self.check()
        out = ["# " + line if line else "#" for line in comment.strip("\n").split("\n")]
        out += ["# (generated by tools/gen_trusses.py)", f'name = "{name}"',
                f'robot = "{robot}"', ""]
        for nid, p in self.nodes.items():
            out += ["[[nodes]]", f'id = "{nid}"', f"p = {vec(p)}", ""]
        for mid, a, b, shape, size, roll in self.members:
            out += ["[[members]]", f'id = "{mid}"', f'from = "{a}"', f'to = "{b}"',
                    f'shape = "{shape}"', f"size = {num(size)}"]
            if roll is not None:
                out.append(f"roll_deg = {num(roll)}")
            out.append("")
        for fid, mid, t, g in self.footholds:
            out += ["[[footholds]]", f'id = "{fid}"', f'pole = "{mid}"', f"t = {num(t)}",
                    f"gamma_deg = {num(g)}", ""]
        for sid, b, f, t in self.steps:
            out += ["[[steps]]", f'id = "{sid}"', f'base = "{b}"', f'from = "{f}"',
                    f'to = "{t}"', 'base_gripper = "g1"', ""]
        if self.steps:
            # The one step as climb C1 too, so that every shipped world has a climb C1.
            _, b, f, t = self.steps[0]
            out += ["[[climbs]]", 'id = "C1"', 'base_gripper = "g1"',
                    f'steps = [["{b}", "{f}", "{t}"]]', ""]
        return "\n".join(out)


def panel_sizes(n, size, rng):
    """n panel sizes: all `size`, or each within +-15 % of it when randomised."""
    return [size * (rng.uniform(0.85, 1.15) if rng else 1.0) for _ in range(n)]


def seeded(seed):
    return random.Random(seed) if seed is not None else None


# ---------------------------------------------------------------------------- the tower

CORNERS = "ABCD"  # counter-clockwise seen from above: A (-,-), B (+,-), C (+,+), D (-,+)
CORNER_SIGNS = {"A": (-1, -1), "B": (1, -1), "C": (1, 1), "D": (-1, 1)}
FACES = ["AB", "BC", "CD", "DA"]  # face XY runs from corner X to corner Y


def tower(panels=12, panel_height=0.7, side=0.8, top_side=0.65, leg_size=0.06,
          strut_size=0.05, brace_size=0.05, plan_braces=True, name="tower-6d",
          robot="climbot6d", seed=None, footholds=None):
    """A lattice tower segment: the world's TOML text.

    panels       number of panels (levels 0..panels);
    panel_height height of a panel, m (randomised per panel with a seed);
    side         side of the square plan at the bottom, m (leg axis to leg axis);
    top_side     the side at the top (the legs taper linearly; = side for straight legs);
    leg_size     diameter of the round legs L<corner><panel>, m;
    strut_size   side of the square horizontal struts H<face><level>, m;
    brace_size   side of the square diagonals D<face><panel> and plan braces P<level>, m;
    plan_braces  a plan brace across the inside at every level (alternating A-C / B-D);
    seed         None (nominal sizes) or a seed that randomises sizes and rolls;
    footholds    add the footholds and step S1 (default: only without a seed).
    """
    rng = seeded(seed)
    if footholds is None:
        footholds = rng is None
    hs = panel_sizes(panels, panel_height, rng)
    levels = [0.0]
    for h in hs:
        levels.append(levels[-1] + h)
    height = levels[-1]
    w = Truss(rng)

    def half(z):
        return 0.5 * (side + (top_side - side) * z / height)

    for i, z in enumerate(levels):
        for c in CORNERS:
            sx, sy = CORNER_SIGNS[c]
            w.node(f"N{c}{i}", [sx * half(z), sy * half(z), z])

    def outward(face):
        """The outward normal of a face's plane (a trapezoid when the tower tapers)."""
        a, b = face[0], face[1]
        pa0, pb0, pa1 = w.nodes[f"N{a}0"], w.nodes[f"N{b}0"], w.nodes[f"N{a}{panels}"]
        nrm = unit(cross(sub(pb0, pa0), sub(pa1, pa0)))
        mid = scale(add(pa0, pb0), 0.5)
        return nrm if dot(nrm, [mid[0], mid[1], 0.0]) > 0 else scale(nrm, -1.0)

    normals = {f: outward(f) for f in FACES}
    for c in CORNERS:
        for i in range(panels):
            w.cylinder("L", f"L{c}{i}", f"N{c}{i}", f"N{c}{i + 1}", leg_size)
    for i in range(panels + 1):
        for f in FACES:
            w.square("H", f"H{f}{i}", f"N{f[0]}{i}", f"N{f[1]}{i}", strut_size, normals[f])
    # zig-zag: in face j, panel i the diagonal rises to the face's second corner when i + j
    # is even; neighbouring faces' diagonals meet at the corners, consecutive panels' at
    # the legs, and no two cross.
    for i in range(panels):
        for j, f in enumerate(FACES):
            lo, hi = (f[0], f[1]) if (i + j) % 2 == 0 else (f[1], f[0])
            w.square("D", f"D{f}{i}", f"N{lo}{i}", f"N{hi}{i + 1}", brace_size, normals[f])
    if plan_braces:
        for i in range(panels + 1):
            a, b = ("A", "C") if i % 2 == 0 else ("B", "D")
            w.square("P", f"P{i}", f"N{a}{i}", f"N{b}{i}", brace_size, [0.0, 0.0, 1.0])

    steps_text = ""
    if footholds:
        if panels < 2:
            raise ValueError("the footholds need at least 2 panels (--panels)")
        # the robot climbs leg A from outside, its grasp z axes along the outward bisector
        # of faces AB and DA (the part of it normal to the leg counts)
        out_a = unit(add(normals["AB"], normals["DA"]))
        # two grasps on one line with parallel approach axes are 0.3-0.6 m apart (l2 + l3
        # = 0.6 m; t2 bends at most 120 deg), so an inchworm move is at most ~0.25 m
        t_a, t_1 = 0.22, norm(w.axis("LA0")[1]) - 0.11
        t_b = t_1 - 0.25
        w.foothold("S_B", "LA0", t_b, out_a)
        w.foothold("S_A", "LA1", t_a, out_a)
        w.foothold("T1", "LA0", t_1, out_a)
        w.steps.append(("S1", "S_A", "S_B", "T1"))
        steps_text = (
            f"Start: g2 holds S_B on leg LA0 (t = {t_b:.2f} m), g1 holds S_A on LA1 (t ="
            f" {t_a:.2f} m, above the level-1 node). Step S1 (base S_A by g1): g2 moves up leg"
            f" A from S_B to T1 (LA0, t = {t_1:.2f} m, below the node), an inchworm move of"
            " 0.25 m. Every grasp z axis points out of the tower corner (the bisector of the"
            " outward normals of faces AB and DA).")
    mm = (lambda v: "40-70 mm") if rng else (lambda v: f"{v * 1000:.0f} mm")
    panel_text = (f"{panels} panels of {panel_height:.3f} m" if rng is None else
                  f"{panels} panels of {min(hs):.3f}-{max(hs):.3f} m")
    braces = ("; a square plan brace P<level> across the inside at every level"
              if plan_braces else "")
    lines = [
        f"{name}: a lattice transmission-tower segment ({robot}), {height:.3f} m tall.",
        f"Four round legs L<corner><panel> ({mm(leg_size)}) at the corners A, B, C, D of a"
        f" square plan, {side:.3f} m side at the bottom, {top_side:.3f} m at the top, split"
        f" at every panel node N<corner><level>; {panel_text}.",
        f"On all four faces AB, BC, CD, DA square horizontal struts H<face><level>"
        f" ({mm(strut_size)}) at every level and one square diagonal D<face><panel>"
        f" ({mm(brace_size)}) per panel and face, in a zig-zag (no two braces cross){braces}.",
        "Square members are rolled so that one face looks out of their truss face (the plan"
        " braces: up).",
        f"{len(w.nodes)} nodes, {len(w.members)} members: {count_kinds(w)}.",
    ]
    if rng:
        lines.append(SEED_NOTE.format(seed=seed, what="panel heights"))
    if steps_text:
        lines.append(steps_text)
    comment = "\n".join(wrap(x) for x in lines)
    return w.toml(name, robot, comment)


# ---------------------------------------------------------------------------- the bridge

SIDES = {"S": -1.0, "N": 1.0}  # the truss at y = -width/2 (south) and +width/2 (north)


def bridge(panels=10, panel_length=0.8, depth=0.9, width=1.2, chord_size=0.06,
           web_size=0.05, beam_size=0.05, laterals=True, name="bridge-5d",
           robot="climbot5d", seed=None, footholds=None):
    """A Pratt bridge-truss segment along x: the world's TOML text.

    panels        number of panels (nodes 0..panels along each chord);
    panel_length  length of a panel, m (randomised per panel with a seed);
    depth         chord axis to chord axis, m;
    width         truss plane to truss plane, m;
    chord_size    diameter of the round chords BC<side><panel>, TC<side><panel>, m;
    web_size      side of the square verticals V<side><node> and diagonals D<side><panel>, m;
    beam_size     side of the square floor beams FB<node>, top struts TS<node> and bottom
                  lateral braces LD<panel>, m;
    laterals      a zig-zag of bottom lateral braces, one per panel;
    seed          None (nominal sizes) or a seed that randomises sizes and rolls;
    footholds     add the footholds and step S1 (default: only without a seed).
    """
    rng = seeded(seed)
    if footholds is None:
        footholds = rng is None
    ls = panel_sizes(panels, panel_length, rng)
    xs = [0.0]
    for L in ls:
        xs.append(xs[-1] + L)
    length = xs[-1]
    w = Truss(rng)
    for s, sy in SIDES.items():
        for i, x in enumerate(xs):
            w.node(f"NB{s}{i}", [x, sy * width / 2, 0.0])
        for i, x in enumerate(xs):
            w.node(f"NT{s}{i}", [x, sy * width / 2, depth])
    up, down = [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]
    for s, sy in SIDES.items():
        out = [0.0, sy, 0.0]
        for i in range(panels):
            w.cylinder("BC", f"BC{s}{i}", f"NB{s}{i}", f"NB{s}{i + 1}", chord_size)
        for i in range(panels):
            w.cylinder("TC", f"TC{s}{i}", f"NT{s}{i}", f"NT{s}{i + 1}", chord_size)
        for i in range(panels + 1):
            w.square("V", f"V{s}{i}", f"NB{s}{i}", f"NT{s}{i}", web_size, out)
        # Pratt: the diagonals fall from the top chord towards midspan
        for i in range(panels):
            if 2 * i + 1 <= panels:
                a, b = f"NT{s}{i}", f"NB{s}{i + 1}"
            else:
                a, b = f"NT{s}{i + 1}", f"NB{s}{i}"
            w.square("D", f"D{s}{i}", a, b, web_size, out)
    for i in range(panels + 1):
        w.square("FB", f"FB{i}", f"NBS{i}", f"NBN{i}", beam_size, down)
    for i in range(panels + 1):
        w.square("TS", f"TS{i}", f"NTS{i}", f"NTN{i}", beam_size, up)
    if laterals:
        for i in range(panels):
            a, b = (f"NBS{i}", f"NBN{i + 1}") if i % 2 == 0 else (f"NBN{i}", f"NBS{i + 1}")
            w.square("LD", f"LD{i}", a, b, beam_size, down)

    steps_text = ""
    if footholds:
        if panels < 2:
            raise ValueError("the footholds need at least 2 panels (--panels)")
        # the robot works on the outer side of the south truss, along its bottom chord
        out_s = [0.0, -1.0, 0.0]
        # grasps 0.3-0.6 m apart on the chord (see the tower): an inchworm move of 0.25 m
        t_a, t_1 = 0.1, norm(w.axis("BCS0")[1]) - 0.23
        t_b = t_1 - 0.25
        w.foothold("S_B", "BCS0", t_b, out_s)
        w.foothold("S_A", "BCS1", t_a, out_s)
        w.foothold("T1", "BCS0", t_1, out_s)
        w.steps.append(("S1", "S_A", "S_B", "T1"))
        steps_text = (
            f"Start: g2 holds S_B on the south bottom chord BCS0 (t = {t_b:.2f} m), g1 holds"
            f" S_A on BCS1 (t = {t_a:.2f} m, past node 1). Step S1 (base S_A by g1): g2 moves"
            f" along the chord from S_B to T1 (BCS0, t = {t_1:.2f} m, before node 1), an"
            " inchworm move of 0.25 m. The grasp z axes point out of the south truss (-y), so"
            " Climbot-5D's links stay in the chord's horizontal plane.")
    mm = (lambda v: "40-70 mm") if rng else (lambda v: f"{v * 1000:.0f} mm")
    panel_text = (f"{panels} panels of {panel_length:.3f} m" if rng is None else
                  f"{panels} panels of {min(ls):.3f}-{max(ls):.3f} m")
    lat = " and a zig-zag of bottom lateral braces LD<panel>" if laterals else ""
    lines = [
        f"{name}: a Pratt bridge-truss segment ({robot}), {length:.3f} m long along x,"
        f" {depth:.3f} m deep (chord axis to chord axis), {width:.3f} m wide (truss plane to"
        f" truss plane), {panel_text}.",
        f"Two planar trusses S (y = {-width / 2:.3f} m) and N (y = {width / 2:.3f} m): round"
        f" bottom and top chords BC<side><panel>, TC<side><panel> ({mm(chord_size)}) split at"
        " every panel node NB<side><node>, NT<side><node>; square verticals V<side><node> and"
        f" diagonals D<side><panel> ({mm(web_size)}; the diagonals fall towards midspan).",
        f"Joined by square floor beams FB<node>, top lateral struts TS<node>{lat}"
        f" ({mm(beam_size)}); no two braces cross.",
        "Square members are rolled so that one face looks out of their truss face (in the"
        " truss planes: sideways out; the floor beams" + (" and laterals" if laterals else "")
        + ": down; the top struts: up).",
        f"{len(w.nodes)} nodes, {len(w.members)} members: {count_kinds(w)}.",
    ]
    if rng:
        lines.append(SEED_NOTE.format(seed=seed, what="panel lengths"))
    if steps_text:
        lines.append(steps_text)
    comment = "\n".join(wrap(x) for x in lines)
    return w.toml(name, robot, comment)


SEED_NOTE = ("Seed {seed}: {what} within +-15 % of the nominal, every member size drawn from"
             " 40-70 mm, every square roll turned by k 90 deg plus up to +-10 deg.")


def wrap(text, width=88):
    """text in lines of at most `width` characters (the "# " of the header included)."""
    return textwrap.fill(text, width - 2, break_long_words=False, break_on_hyphens=False)


def count_kinds(w):
    """"48 L, 52 H, ...": the members of each kind (id prefix)."""
    return ", ".join(f"{n} {k}" for k, n in w.kinds.items())


# ---------------------------------------------------------------------------- writing


def write(path, text):
    """Writes text to path atomically: a temporary file beside it, then os.replace."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def main(argv=None):
    ap = argparse.ArgumentParser(
        description="Write trussclimb's shipped truss worlds (no options), or one tower or "
        "bridge with other parameters.")
    kind = ap.add_mutually_exclusive_group()
    kind.add_argument("--tower", action="store_true", help="write one tower (needs --out)")
    kind.add_argument("--bridge", action="store_true", help="write one bridge (needs --out)")
    ap.add_argument("--out", help="the world file to write")
    ap.add_argument("--name", help="the world's name (default: --out's name without .toml)")
    ap.add_argument("--robot", help="climbot5d, climbot6d or a URDF path (default: "
                    "climbot6d for a tower, climbot5d for a bridge)")
    ap.add_argument("--panels", type=int, help="number of panels (tower 12, bridge 10)")
    ap.add_argument("--panel-height", type=float, help="tower panel height, m (0.7)")
    ap.add_argument("--panel-length", type=float, help="bridge panel length, m (0.8)")
    ap.add_argument("--side", type=float, help="tower plan side at the bottom, m (0.8); "
                    "alone it gives straight legs")
    ap.add_argument("--top-side", type=float, help="tower plan side at the top, m (0.65)")
    ap.add_argument("--depth", type=float, help="bridge depth, m (0.9)")
    ap.add_argument("--width", type=float, help="bridge width, m (1.2)")
    ap.add_argument("--seed", type=int, help="randomise panel sizes (+-15 %%), member sizes "
                    "(40-70 mm) and square rolls (k 90 deg +- 10 deg); no footholds")
    ap.add_argument("--footholds", action="store_true",
                    help="keep the footholds and step S1 with --seed")
    a = ap.parse_args(argv)

    if not (a.tower or a.bridge):
        extra = [k for k in ("out", "name", "robot", "panels", "panel_height", "panel_length",
                             "side", "top_side", "depth", "width", "seed")
                 if getattr(a, k) is not None] + (["footholds"] if a.footholds else [])
        if extra:
            ap.error("--tower or --bridge is needed with --" + extra[0].replace("_", "-"))
        root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
        for fname, text in (("tower-6d.toml", tower()), ("bridge-5d.toml", bridge())):
            path = os.path.normpath(os.path.join(root, "worlds", fname))
            write(path, text)
            print(f"wrote {path}")
        return 0
    if not a.out:
        ap.error("--out is needed with --tower or --bridge")
    if a.tower and (a.panel_length is not None or a.depth is not None or a.width is not None):
        ap.error("--panel-length, --depth and --width are for --bridge")
    if a.bridge and (a.panel_height is not None or a.side is not None
                     or a.top_side is not None):
        ap.error("--panel-height, --side and --top-side are for --tower")
    if a.panels is not None and a.panels < 1:
        ap.error("--panels must be at least 1")
    for k in ("panel_height", "panel_length", "side", "top_side", "depth", "width"):
        v = getattr(a, k)
        if v is not None and not (math.isfinite(v) and v > 0):
            ap.error(f"--{k.replace('_', '-')} must be a positive number")
    name = a.name or os.path.splitext(os.path.basename(a.out))[0]
    kw = {"name": name, "seed": a.seed}
    if a.footholds:
        kw["footholds"] = True
    if a.robot:
        kw["robot"] = a.robot
    if a.panels is not None:
        kw["panels"] = a.panels
    if a.tower:
        for k in ("panel_height", "side", "top_side"):
            if getattr(a, k) is not None:
                kw[k] = getattr(a, k)
        if a.side is not None and a.top_side is None:
            kw["top_side"] = a.side  # --side alone: straight legs
    else:
        for k in ("panel_length", "depth", "width"):
            if getattr(a, k) is not None:
                kw[k] = getattr(a, k)
    try:
        text = tower(**kw) if a.tower else bridge(**kw)
    except ValueError as e:
        ap.exit(2, f"{ap.prog}: error: {e}\n")
    write(a.out, text)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
