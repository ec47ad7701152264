"""Answers the hidden tests of exercise set 5 must judge by their idea.

The wrong idea (q3): "the weighted mean of the particles is the mean of their
positions". The set's earlier q3 gave the cloud equal weights, and its hidden
test compared ``mean_error`` with the distance of ``xy.mean(axis=0)``, so this
answer scored full marks there. Checked by grading against the earlier master
(``git show bb21783:solutions/05_particle_filters.ipynb``, autograder built with
``msslam_teach.grading.build_autograder``): its solved notebook with this q3
answer put in scored 2/2 on q3. The new cloud carries uneven weights (the far
group fits the readings half as well) and the hidden test recomputes the
weighted mean, so the plain mean, 20.3 in from (25, 20) instead of 12.4 in,
loses q3's points.

The alternatives: q1 by multinomial resampling through ``rng.choice`` (the
earlier q1 matched the library's systematic resampler index for index, so any
other correct resampler failed it); q2 drawing the distance error before the
heading error (the earlier q2 matched the library's random stream); q5 through
``logsumexp`` instead of subtracting the largest log-weight.
"""

REASONING = ["q5", "q6"]

ALTERNATIVES = {
    "q1": """def resample(w, rng):
    w = np.asarray(w, dtype=float)
    return rng.choice(w.size, size=w.size, p=w / w.sum())
""",
    "q2": """def predict(x, y, theta, turn, drive, sigma_d, sigma_theta, rng):
    n = np.size(x)
    e2 = rng.standard_normal(n)   # the distance error first this time
    e1 = rng.standard_normal(n)
    th = (np.asarray(theta) + turn + sigma_theta * e1 + np.pi) % (2 * np.pi) - np.pi
    d = drive + sigma_d * e2
    return x + d * np.cos(th), y + d * np.sin(th), th
""",
    "q5": """from scipy.special import logsumexp


def ess(log_w):
    lw = np.asarray(log_w, dtype=float)
    return float(np.exp(2 * logsumexp(lw) - logsumexp(2 * lw)))


ess_by_hand = 2.909
per_step = np.array([ess(np.log(np.clip(wt, 1e-300, None))) for wt in tracking["weights"]])
worst_step = int(per_step.argmin())
worst_ess = float(per_step[worst_step])
""",
}

WRONG = {
    "question": "q3",
    "idea": "the weighted mean of the particles is the plain mean of their positions",
    "answer": """def heaviest_cluster_centre(xy, w, labels):
    xy, w, labels = np.asarray(xy, dtype=float), np.asarray(w, dtype=float), np.asarray(labels)
    best = np.argmax(np.bincount(labels, weights=w))
    m = labels == best
    return (w[m, None] * xy[m]).sum(axis=0) / w[m].sum()


mean_error = np.hypot(*(xy.mean(axis=0) - [25, 20]))
kmeans_error = np.hypot(*(heaviest_cluster_centre(xy, w, labels) - [25, 20]))
""",
}
