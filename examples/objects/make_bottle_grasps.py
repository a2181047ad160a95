#!/usr/bin/env python3
"""Writes bottle_grasps.csv, the grasp-sample file of the custom_object example.

The samples are SIMULATED: drawn around grasps we chose by hand for the bottle
of bottle.obj (body radius 3.5 cm up to 15 cm, neck radius 1.4 cm up to 22 cm),
for two tasks. A lab replaces this file by its own recorded grasps (the format
is docs/data-format.md, "Grasp sample files"). Run from this folder:

    python3 make_bottle_grasps.py

Attributes are in the object frame: the unit palm direction, the palm centre
(m), the closures of thumb, index and middle in [0, 1].
"""
import math
import random

rng = random.Random(19)
PER_TASK = 24
BODY_R, NECK_R = 0.035, 0.014


def side(phi, z, r, tilt):
    """A side grasp: palm at azimuth phi, height z, distance r from the axis,
    facing the axis, tilted down by tilt."""
    c, s = math.cos(phi), math.sin(phi)
    centre = (r * c + rng.gauss(0, 0.004), r * s + rng.gauss(0, 0.004), z + rng.gauss(0, 0.004))
    d = (-c * math.cos(tilt), -s * math.cos(tilt), -math.sin(tilt))
    n = math.sqrt(sum(x * x for x in d))
    return tuple(x / n for x in d), centre


def closures(mean, sd):
    return tuple(min(1.0, max(0.0, rng.gauss(m, sd))) for m in mean)


def draw(task, source):
    standoff = 0.025 if source == "robot" else 0.02
    if task == "pour":
        # the body, from the side opposite the spout direction (+x), level
        spread = 0.3 if source == "robot" else 0.5
        d, c = side(rng.gauss(math.pi, spread), rng.gauss(0.08, 0.012),
                    rng.gauss(BODY_R + standoff, 0.003), rng.gauss(0.0, 0.08))
        k = closures((0.75, 0.75, 0.75), 0.05)
    else:
        # hand_over: from above, around the neck and cap, leaving the body
        # free for the receiver
        height = 0.03 if source == "robot" else 0.025
        c = (rng.gauss(0, 0.006), rng.gauss(0, 0.006), 0.22 + height + rng.gauss(0, 0.004))
        d = (rng.gauss(0, 0.1), rng.gauss(0, 0.1), -1.0)
        n = math.sqrt(sum(x * x for x in d))
        d = tuple(x / n for x in d)
        k = closures((0.6, 0.6, 0.6), 0.06)
    return d + c + k


def fmt(v):
    return repr(round(v, 6))


header = ("source,task,palm_direction_x,palm_direction_y,palm_direction_z,"
          "palm_centre_x,palm_centre_y,palm_centre_z,closure_thumb,closure_index,closure_middle")
lines = [header]
for task in ("pour", "hand_over"):
    for source in ("robot", "operator"):
        for _ in range(PER_TASK):
            a = draw(task, source)
            # re-normalise after rounding so the direction stays unit to 1e-9
            d = [round(x, 9) for x in a[:3]]
            n = math.sqrt(sum(x * x for x in d))
            d = [x / n for x in d]
            lines.append(",".join([source, task] + [repr(x) for x in d] + [fmt(x) for x in a[3:]]))
with open("bottle_grasps.csv", "w") as f:
    f.write("\n".join(lines) + "\n")
print(f"wrote bottle_grasps.csv: {len(lines) - 1} grasps")
