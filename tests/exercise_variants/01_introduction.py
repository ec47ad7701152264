"""Answers the hidden tests of exercise set 1 must judge by their idea.

The wrong idea (q2): wrap the heading with ``np.arctan2(np.sin(h), np.cos(h))``,
believing it returns [-pi, pi). It returns (-pi, pi]: a heading along -x comes
out as +pi, outside the half-open interval the question asks for (a heading
bin index ``floor((theta + pi) / (2 pi) * n)`` is then ``n``, one past the last
bin). The earlier tests passed it: graded against the set's previous master
(``git show bb21783:solutions/01_introduction.ipynb``, autograder built with
``msslam_teach.grading.build_autograder``, the key's answers elsewhere) it
scored q2 4/4, because none of their headings lands exactly on pi. The new
hidden test drives two quarter turns (heading exactly pi) and fails it.

The alternatives: the MSE as a dot product of the distances (q3), and
question 4 answered by simulation instead of the derivation (40 000 noisy
straight runs; the crossing read off the simulated standard deviations).
"""

REASONING = ["q4"]

ALTERNATIVES = {
    "q3": """def position_mse(estimates, truth):
    e, t = np.asarray(estimates, dtype=float), np.asarray(truth, dtype=float)
    distances = np.hypot(e[:, 0] - t[:, 0], e[:, 1] - t[:, 1])
    return float(np.dot(distances, distances) / distances.size)
""",
    "q4": """rng = np.random.default_rng(0)
L, sigma_theta, sigma_d, trials, n_max = 5.0, 0.01, 1.0, 40000, 60
eps = rng.normal(0.0, sigma_theta, (trials, n_max))
delta = rng.normal(0.0, sigma_d, (trials, n_max))
heading = np.cumsum(eps, axis=1)
x = np.cumsum((L + delta) * np.cos(heading), axis=1) - L * np.arange(1, n_max + 1)
y = np.cumsum((L + delta) * np.sin(heading), axis=1)
along, across = x.std(axis=0), y.std(axis=0)
sd_along, sd_across = along[29], across[29]
crossing = int(np.argmax(across >= along)) + 1
""",
}

WRONG = {
    "question": "q2",
    "idea": "np.arctan2(sin, cos) wraps a heading to [-pi, pi)",
    "answer": """def dead_reckon(start, turns, drives):
    start = np.asarray(start, dtype=float)
    heading = start[2] + np.cumsum(np.asarray(turns, dtype=float))
    drives = np.asarray(drives, dtype=float)
    x = start[0] + np.cumsum(drives * np.cos(heading))
    y = start[1] + np.cumsum(drives * np.sin(heading))
    return np.column_stack([x, y, np.arctan2(np.sin(heading), np.cos(heading))])
""",
}
