"""Answers the hidden tests of exercise set 3b must judge by their idea.

The wrong idea (q2): the two noises swapped in the steady state, the
prediction adding the reading's variance r and the update weighing the
motion's q (P = P q / (P + q) + r, K = P / (P + q)). At q = r, the only case
the set's earlier q2 asked about, that gives the right golden-ratio gain, so
the earlier tests passed it. Checked by grading against the earlier master
(``git show bb21783:solutions/03b_gaussian_filters.ipynb``, autograder built
with ``msslam_teach.grading.build_autograder``): its solved notebook with this
q2 answer put in scored 2/2 on q2. The new part (d) has q = 1 and r = 4 in²,
where the swap gives 0.83 instead of 0.39, and loses q2's points.

The alternatives: q1 in the precision form (precisions add, the precision-
weighted mean, the gain as posterior variance over r); q3 with the Jacobians
written through the bearing angle and rotation matrices; q4 in the
information form.
"""

REASONING = ["q2", "q5"]

ALTERNATIVES = {
    "q1": """def kf1d_step(mean, var, move, q, z, r):
    m_bar, v_bar = mean + move, var + q
    v = 1.0 / (1.0 / v_bar + 1.0 / r)      # precisions add
    m = v * (m_bar / v_bar + z / r)         # the precision-weighted mean
    return m, v, v / r                      # K = v_bar / (v_bar + r) = v / r
""",
    "q3": """def H_range_bearing(pose, landmark):
    d = np.asarray(landmark, dtype=float) - np.asarray(pose, dtype=float)[:2]
    r = np.linalg.norm(d)
    a = np.arctan2(d[1], d[0])           # the landmark's direction in the room
    return np.array([[-np.cos(a), -np.sin(a), 0.0],
                     [np.sin(a) / r, -np.cos(a) / r, -1.0]])


def G_odometry(pose, turn, drive):
    t = pose[2] + turn
    step = drive * np.array([np.cos(t), np.sin(t)])
    rot90 = np.array([[0.0, -1.0], [1.0, 0.0]])   # d(step)/d(theta) is the step turned by 90 degrees
    G = np.eye(3)
    G[:2, 2] = rot90 @ step
    return G
""",
    "q4": """def ekf_update(mu, Sigma, z, landmark, R):
    mu = np.asarray(mu, dtype=float)
    d = np.asarray(landmark, dtype=float) - mu[:2]
    z_hat = np.array([np.hypot(*d), np.arctan2(d[1], d[0]) - mu[2]])
    H = np.asarray(H_range_bearing(mu, landmark), dtype=float)
    nu = np.asarray(z, dtype=float) - z_hat
    nu[1] = wrap_angle(nu[1])
    Rinv = np.linalg.inv(R)
    Sigma_new = np.linalg.inv(np.linalg.inv(Sigma) + H.T @ Rinv @ H)   # information form
    return mu + Sigma_new @ H.T @ Rinv @ nu, Sigma_new
""",
}

WRONG = {
    "question": "q2",
    "idea": "the two noises swapped in the steady state: the prediction adds r and the update weighs q",
    "answer": """K_a = 4 / 5
sigma_b = np.sqrt(4 / 5)


def steady_gain(q, r):
    P = (r + np.sqrt(r * r + 4 * q * r)) / 2   # from P = P q / (P + q) + r
    return P / (P + q)


K_inf = steady_gain(1.0, 1.0)
K_inf_2 = steady_gain(1.0, 4.0)
""",
}
