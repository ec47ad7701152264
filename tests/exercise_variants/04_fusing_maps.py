"""Answers the hidden tests of exercise set 4 must judge by their idea.

The wrong idea (q4): "fusing two maps means adding them", the thesis' Alg. 5
sum in place of the product the question asks for. Where the ring and the IR
map both peak at the robot, the sum's largest cell is the product's, so the
set's earlier tests passed it. Checked by grading against the earlier master
(``git show bb21783:solutions/04_fusing_maps.ipynb``, autograder built with
``msslam_teach.grading.build_autograder``): its solved notebook with this q4
answer put in scored 2/2 on q4. The new hidden test compares a place where
both maps agree moderately (0.5 and 0.5) with one where only the ring is sure
(1.0 and 0.1): the product picks the first, the sum the second.

The alternatives: q1 through a rotation into the beam's frame by complex
numbers; q2 by stacking the maps and ``np.nansum``; q5 through the general
formula for S sensors instead of the numbers.
"""

REASONING = ["q5"]

ALTERNATIVES = {
    "q1": """def light_map(xs, ys, beacon, heading, bearing, sigma, width0=1.0, max_range=100.0):
    # the offset of each cell from the beacon, rotated so the beam points along +real
    p = np.asarray(xs, dtype=float)[None, :] + 1j * np.asarray(ys, dtype=float)[:, None]
    rel = (complex(beacon[0], beacon[1]) - p) * np.exp(-1j * (heading + bearing))
    s, t = rel.real, rel.imag
    width = width0 + np.clip(s, 0.0, None) * np.tan(sigma)
    inside = (s >= 0) & (s <= max_range)
    return np.where(inside, np.exp(-0.5 * (t / width) ** 2), 0.0)
""",
    "q2": """def weighted_fusion(maps, weights):
    names = list(maps)
    for name in names:
        if weights.get(name, 1.0) < 0:
            raise ValueError(f"sensor {name}: negative weight {weights[name]}")
    stack = np.stack([np.asarray(maps[n], dtype=float) for n in names])
    c = np.array([weights.get(n, 1.0) for n in names]).reshape((-1,) + (1,) * (stack.ndim - 1))
    silent = np.all(np.isnan(stack), axis=tuple(range(1, stack.ndim)))
    return np.nansum(np.where(silent.reshape(c.shape), 0.0, c * stack), axis=0)
""",
    "q5": """def sum_ratio(rho, agreeing):
    return (1 + agreeing) / (1 / rho + agreeing)


ratio_sum = sum_ratio(3, 3)
ratio_product = 3.0
ratio_sum_two = sum_ratio(3, 1)
ratio_sum_limit = sum_ratio(1e12, 3)
""",
}

WRONG = {
    "question": "q4",
    "idea": "fusing two maps means adding them (the thesis' Alg. 5 sum) rather than multiplying",
    "answer": """pose = np.array([30.0, 50.0, 0.4])
previous = pose[:2] - 5.0 * np.array([np.cos(pose[2]), np.sin(pose[2])])
maps, readings = sensor_maps_at(world, pose, ("ir",), seed=0, grid=grid)
ir = maps["ir"]


def find_robot(xs, ys, ring, other):
    fused = np.asarray(ring) + np.asarray(other)
    iy, ix = np.unravel_index(int(np.argmax(fused)), fused.shape)
    return np.array([xs[ix], ys[iy]])
""",
}
