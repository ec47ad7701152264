"""Exercise set 7 (multi-sensor FastSLAM): answers the hidden tests must judge by their idea.

REASONING: q4 asks for the pose Jacobian derived on paper (graded against finite differences
of the observation model), q5 for the weight ratio of two particles computed by hand (graded by
the number and the choice of the heavier particle).

ALTERNATIVES: correct answers by other methods than the key's.
* q1 solves with ``np.linalg.solve`` instead of inverting S and updates the covariance in
  Joseph form, (I - KH) P (I - KH)^T + K R K^T: the same numbers.
* q3 walks the thesis' roulette wheel literally, vectorized: one uniform number a draw, scaled
  by the total weight, located in the cumulative sum with ``searchsorted``. Its random stream
  differs from ``rng.choice``'s, so the set's old hidden test, which demanded the exact stream of
  ``rng.choice(p=...)``, gave it 0 of its points; the new test judges the counts by a chi-square
  test and passes it.
* q4 differentiates the observation model numerically (central differences) instead of
  writing the derived entries.

WRONG: the student believed that a weight of 0 means "no opinion", like NaN, and masked the
sensors with ``w > 0``. Then a particle that one sensor rules out (weight 0) while the others
abstain gets NaN, the filter's "no opinion", instead of 0, and survives the resampling.
Verified against the old tests: the master of commit bb21783 (``git show
bb21783:solutions/07_fastslam.ipynb``) was built into an autograder with
``msslam_teach.grading.build_autograder`` and this answer put into its solved notebook; it
scored q2 3/3 there (its random weights are never exactly 0). Under the new tests it scores
q2 2.4/3: it fails the hidden test with exact zeros.
"""

REASONING = ["q4", "q5"]

ALTERNATIVES = {
    "q1": """def ekf_landmark_update(mean, cov, pose, z, R):
    mean = np.asarray(mean, dtype=float)
    cov = np.asarray(cov, dtype=float)
    R = np.asarray(R, dtype=float)
    px, py, th = (float(v) for v in pose)
    d = mean - np.array([px, py])
    q = float(d @ d)
    z_hat = np.array([np.sqrt(q), np.arctan2(d[1], d[0]) - th])
    H = np.array([[d[0], d[1]], [-d[1] / np.sqrt(q), d[0] / np.sqrt(q)]]) / np.sqrt(q)
    S = H @ cov @ H.T + R
    K = np.linalg.solve(S, H @ cov).T          # cov H^T S^-1, with S symmetric
    nu = np.asarray(z, dtype=float) - z_hat
    nu[1] = np.arctan2(np.sin(nu[1]), np.cos(nu[1]))
    A = np.eye(2) - K @ H
    new_cov = A @ cov @ A.T + K @ R @ K.T      # Joseph form
    d2 = float(nu @ np.linalg.solve(S, nu))
    like = float(np.exp(-0.5 * d2 - 0.5 * np.log(np.linalg.det(2 * np.pi * S))))
    return mean + K @ nu, new_cov, like
""",
    "q3": """def roulette_draw(weights, n, rng):
    w = np.asarray(weights, dtype=float).ravel()
    if np.isnan(w).any() or (w < 0).any():
        raise ValueError("weights must be >= 0 and not NaN")
    total = w.sum()
    if total <= 0:
        raise ValueError("the weights sum to 0")
    edges = np.cumsum(w)
    picks = rng.random(int(n)) * total         # the thesis' number below the total weight
    idx = np.searchsorted(edges, picks, side="right")
    return np.minimum(idx, w.size - 1).astype(int)
""",
    "q4": """def pose_jacobian(pose, landmark):
    pose = np.asarray(pose, dtype=float)
    m = np.asarray(landmark, dtype=float)
    def h(p):
        d = m - p[:2]
        return np.array([np.hypot(d[0], d[1]), np.arctan2(d[1], d[0]) - p[2]])
    J = np.zeros((2, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = 1e-5
        diff = h(pose + e) - h(pose - e)
        diff[1] = (diff[1] + np.pi) % (2 * np.pi) - np.pi
        J[:, j] = diff / 2e-5
    return J
""",
}

WRONG = {
    "question": "q2",
    "idea": "a weight of 0 means no opinion, like NaN",
    "answer": """def fuse_sum(weights, sensor_weights=None):
    table = sensor_weights or {}
    names = list(weights)
    stack = np.vstack([np.asarray(weights[n], dtype=float) for n in names])
    c = np.array([float(table.get(n, 1.0)) for n in names])[:, None]
    has = (np.nan_to_num(stack, nan=0.0) > 0) & (c > 0)     # a zero weight taken for "no opinion"
    total = np.where(has, c * np.nan_to_num(stack), 0.0).sum(axis=0)
    return np.where(has.any(axis=0), total, np.nan)
""",
}
