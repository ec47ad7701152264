"""Exercise set 9: answers the hidden tests must judge by their idea, not by the key's code."""

REASONING = ["q6"]

ALTERNATIVES = {
    # the geometric circle fit: minimise the radial errors by Gauss-Newton, from the centroid
    "q5": """def hard_iron_offset(mx, my):
    mx, my = np.asarray(mx, dtype=float), np.asarray(my, dtype=float)
    c = np.array([mx.mean(), my.mean()])
    for _ in range(100):
        dx, dy = mx - c[0], my - c[1]
        rho = np.hypot(dx, dy)
        r = rho.mean()
        J = np.column_stack([-dx / rho, -dy / rho])          # d rho / d centre
        res = rho - r
        J = J - J.mean(axis=0)                                 # r is the mean radius, eliminated
        step = np.linalg.lstsq(J, -res, rcond=None)[0]
        c = c + step
        if np.hypot(*step) < 1e-10:
            break
    return float(c[0]), float(c[1])
""",
    # the centroid's error by simulating the turn instead of the formula
    "q6": """psi = np.linspace(0.0, 4 * np.pi / 3, 100001)
centroid_error = float(np.hypot(np.mean(50 * np.cos(psi)), np.mean(50 * np.sin(psi))))
""",
}

WRONG = {
    # The set before this change (git show bb21783:solutions/09_robot_lab.ipynb) had no question on
    # the link's check at all, so it could not tell this idea from a right one; the question's visible
    # test is the chapter's own example (one byte changed, "17 DRIVE 5" -> "17 DRIVE 6"), which a sum
    # passes too. Verified by grading: the sum passes the visible test and loses q4's points on the
    # hidden swaps.
    "question": "q4",
    "idea": "a checksum is the sum of the bytes modulo 256: it changes when any byte changes, so it catches the damage",
    "answer": """def frame_check(body):
    return sum(bytes(body)) % 256
""",
}
