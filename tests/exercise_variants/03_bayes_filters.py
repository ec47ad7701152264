"""Answers the hidden tests of exercise set 3 must judge by their idea.

The wrong idea (q2): a posterior whose total is *close to* zero is treated as
zero (``np.isclose(total, 0)``, absolute tolerance 1e-8), so the update raises
"zero everywhere". The earlier tests passed it: graded against the set's
previous master (``git show bb21783:solutions/03_bayes_filters.ipynb``,
autograder built with ``msslam_teach.grading.build_autograder``, the key's
answers elsewhere) it scored q2 3/3, since their totals are either 0 or of
order 1. It is wrong because the normaliser eta is relative: likelihoods that
are all small (1e-12 per cell, common for a product of several sensors) still
carry their ratios, and a uniform likelihood leaves the belief unchanged
however small it is. The new hidden test feeds it such likelihoods.

The alternatives: the predict line as a transition matrix built by
broadcasting instead of a convolution (q1), the hand step on the ring with an
explicit transition matrix (q4), and the share of belief on the true
hypothesis measured by running the filter instead of reasoned (q5).
"""

REASONING = ["q4", "q5"]

ALTERNATIVES = {
    "q1": """def predict(belief, shift, sigma):
    b = np.asarray(belief, dtype=float)
    h = int(np.ceil(abs(shift) + 4 * sigma)) + 1
    offsets = np.arange(-h, h + 1)
    weights = np.exp(-0.5 * ((offsets - shift) / sigma) ** 2)
    weights = weights / weights.sum()
    d = np.arange(b.size)[:, None] - np.arange(b.size)[None, :]     # i - j
    T = np.zeros((b.size, b.size))
    inside = np.abs(d) <= h
    T[inside] = weights[d[inside] + h]
    return T @ b
""",
    "q4": """T = np.zeros((5, 5))                   # T[i, j] = p(now i | was j)
for j in range(5):
    T[(j + 1) % 5, j] += 0.8
    T[j, j] += 0.2
prior = np.array([0.1, 0.4, 0.2, 0.2, 0.1])
bar = T @ prior
z_given_x = np.where(np.isin(np.arange(5), [0, 3]), 0.6, 0.2)
unnormalised = z_given_x * bar
pred_3 = float(bar[3])
eta = float(1 / unnormalised.sum())
post_3 = float(unnormalised[3] * eta)
""",
    "q5": """line_reg = bayes1d.joist_line(builtin_map("default").joists)
shares = []
for seed in range(5):
    r = bayes1d.simulate_line(line_reg, 25, np.random.default_rng(100 + seed), start=5.5, motion_sigma=0.5, sensor_sigma=0.1)
    b = np.full(line_reg.n, 1.0 / line_reg.n)
    for move, z in zip(r.moves, r.readings):
        b = update(predict(b, move, 0.5), bayes1d.joist_likelihood_1d(z, line_reg.expected, 0.25))
    shares.append(b[np.abs(line_reg.positions - r.truth[-1]) <= 6].sum())
p_true = float(np.mean(shares))
surviving = "d"
""",
}

WRONG = {
    "question": "q2",
    "idea": "a posterior total close to zero (np.isclose) is zero: the readings ruled out every cell",
    "answer": """def update(belief, likelihood):
    post = np.asarray(belief, dtype=float) * np.asarray(likelihood, dtype=float)
    total = post.sum()
    if np.isclose(total, 0.0):
        raise ValueError("posterior is zero everywhere: the reading rules out every cell")
    return post / total
""",
}
