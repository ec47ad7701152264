"""Answers the hidden tests of exercise set 2 must judge by their idea.

The wrong idea (q1): a point exactly ``width`` across the pattern is still on
the joist (``<=`` instead of ``<``). On random real coordinates the two tests
never differ, and the earlier tests passed it: graded against the set's
previous master (``git show bb21783:solutions/02_simulated_world.ipynb``,
autograder built with ``msslam_teach.grading.build_autograder``, the key's
answers elsewhere) it scored q1 3/3. On the book's grid of whole inches it
is wrong by a whole row a period: a 2-in joist of the default map covers 3 of
every 18 rows instead of 2, half as much floor again. The new hidden test
counts the rows.

The alternatives: the beam end points as complex numbers (q2), and question
4 by brute-force geometry instead of reasoning: the perpendicular distance of
the corner from every beam by vector projection, and the largest distance by
scanning it on a fine grid.
"""

REASONING = ["q4"]

ALTERNATIVES = {
    "q2": """def beam_end_points(pose, angles, ranges):
    x, y, theta = (float(v) for v in pose)
    r = np.asarray(ranges, dtype=float)
    a = np.asarray(angles, dtype=float)
    ok = r < np.inf
    z = complex(x, y) + r[ok] * np.exp(1j * (theta + a[ok]))
    return np.stack([z.real, z.imag], axis=-1).reshape(-1, 2)
""",
    "q4": """beams = NoiseConfig().beam_angles()
u = np.stack([np.cos(beams), np.sin(beams)], axis=1)     # unit vector of every beam


def within(r, rho=2.0):
    p = np.array([r, 0.0])                                # the corner, straight ahead
    t = np.clip(u @ p, 0.0, None)                         # projection onto each ray (rays start at the robot)
    return int(np.sum(np.linalg.norm(p - t[:, None] * u, axis=1) <= rho))


n40, n80 = within(40.0), within(80.0)
rs = np.arange(1.0, 200.0, 0.01)
r4 = float(max(r for r in rs if within(r) >= 4))
""",
}

WRONG = {
    "question": "q1",
    "idea": "a point exactly `width` across is still over the joist (<= instead of <)",
    "answer": """def is_joist(x, y, spacing, width, offset=0.0, angle=0.0):
    across = np.asarray(x, dtype=float) * np.sin(angle) + np.asarray(y, dtype=float) * np.cos(angle) + offset
    return np.mod(across, spacing + width) <= width
""",
}
