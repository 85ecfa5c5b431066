#!/usr/bin/env python3
"""Writes the concave mesh objects of scenarios/libraries/household.yaml as OBJ files, one
closed convex piece per OBJ object ('o' line), so that `collision: {mode: submeshes}` gives
MuJoCo one convex part per piece: a mug (wall in 12 sectors, a bottom, a handle in 4 sectors),
a roll of tape (12 sectors) and an L-shaped bracket (two plates). Units: metres, z up.
Run from anywhere: python3 models/objects/make_meshes.py (rewrites the files beside it)."""
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))


class Obj:
    def __init__(self, comment):
        self.lines = ["# " + comment, "# written by models/objects/make_meshes.py"]
        self.nv = 0

    def piece(self, name, verts, faces):
        self.lines.append("o " + name)
        for v in verts:
            self.lines.append("v %.6f %.6f %.6f" % v)
        for f in faces:
            self.lines.append("f " + " ".join(str(self.nv + i + 1) for i in f))
        self.nv += len(verts)

    def write(self, name):
        with open(os.path.join(HERE, name), "w") as fh:
            fh.write("\n".join(self.lines) + "\n")


def annular_sector(r_in, r_out, z0, z1, a0, a1, n, frame=lambda p: p):
    """A closed sector of a thick ring about z, faces counter-clockwise seen from outside."""
    verts = []
    for i in range(n + 1):
        a = a0 + (a1 - a0) * i / n
        c, s = math.cos(a), math.sin(a)
        for r in (r_in, r_out):
            for z in (z0, z1):
                verts.append(frame((r * c, r * s, z)))
    idx = lambda i, ro, zi: 4 * i + 2 * ro + zi
    faces = []
    for i in range(n):
        a, b = i, i + 1
        faces += [(idx(a, 1, 0), idx(b, 1, 0), idx(b, 1, 1), idx(a, 1, 1))]  # outer wall
        faces += [(idx(a, 0, 0), idx(a, 0, 1), idx(b, 0, 1), idx(b, 0, 0))]  # inner wall
        faces += [(idx(a, 0, 1), idx(a, 1, 1), idx(b, 1, 1), idx(b, 0, 1))]  # top
        faces += [(idx(a, 0, 0), idx(b, 0, 0), idx(b, 1, 0), idx(a, 1, 0))]  # bottom
    faces += [(idx(0, 0, 0), idx(0, 1, 0), idx(0, 1, 1), idx(0, 0, 1))]      # start cap
    faces += [(idx(n, 0, 0), idx(n, 0, 1), idx(n, 1, 1), idx(n, 1, 0))]      # end cap
    return verts, faces


def disc(r, z0, z1, n):
    verts = [(0, 0, z0), (0, 0, z1)]
    for i in range(n):
        a = 2 * math.pi * i / n
        verts += [(r * math.cos(a), r * math.sin(a), z0), (r * math.cos(a), r * math.sin(a), z1)]
    faces = []
    for i in range(n):
        j = (i + 1) % n
        b0, t0, b1, t1 = 2 + 2 * i, 3 + 2 * i, 2 + 2 * j, 3 + 2 * j
        faces += [(0, b1, b0), (1, t0, t1), (b0, b1, t1, t0)]
    return verts, faces


def box(lo, hi):
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    verts = [(x, y, z) for z in (z0, z1) for y in (y0, y1) for x in (x0, x1)]
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    return verts, faces


def mug():
    o = Obj("mug: 80 mm across, 95 mm tall, 5 mm wall, handle on +x")
    r_out, wall, h, base = 0.040, 0.005, 0.095, 0.006
    sectors = 12
    for k in range(sectors):
        a0, a1 = 2 * math.pi * k / sectors, 2 * math.pi * (k + 1) / sectors
        o.piece("wall_%d" % k, *annular_sector(r_out - wall, r_out, 0.0, h, a0, a1, 2))
    o.piece("bottom", *disc(r_out - wall + 0.0005, 0.0, base, 24))
    # The handle: a half ring in the xz plane beside the wall, 12 mm wide.
    cx, cz = r_out + 0.002, h / 2
    frame = lambda p: (cx + p[0], p[2], cz + p[1])  # ring plane xz, its thickness along y
    for k in range(4):
        a0, a1 = -math.pi / 2 + math.pi * k / 4, -math.pi / 2 + math.pi * (k + 1) / 4
        o.piece("handle_%d" % k, *annular_sector(0.020, 0.027, -0.006, 0.006, a0, a1, 3, frame))
    o.write("mug.obj")


def tape_roll():
    o = Obj("roll of tape: 100 mm across, 76 mm core, 48 mm wide")
    for k in range(12):
        a0, a1 = 2 * math.pi * k / 12, 2 * math.pi * (k + 1) / 12
        o.piece("sector_%d" % k, *annular_sector(0.038, 0.050, -0.024, 0.024, a0, a1, 2))
    o.write("tape_roll.obj")


def bracket():
    o = Obj("L bracket: two 60 x 40 x 6 mm plates at a right angle")
    o.piece("base", *box((0.0, -0.02, 0.0), (0.06, 0.02, 0.006)))
    o.piece("upright", *box((0.0, -0.02, 0.006), (0.006, 0.02, 0.06)))
    o.write("bracket.obj")


if __name__ == "__main__":
    mug()
    tape_roll()
    bracket()
