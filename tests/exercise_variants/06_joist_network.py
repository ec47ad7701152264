"""Exercise set 6: answers the hidden tests must judge by their idea, not by the key's code."""

REASONING = ["q7"]

ALTERNATIVES = {
    # the bits by string formatting instead of shifts
    "q1": """def binary_bits(cells, bits):
    cells = [int(c) for c in np.asarray(cells).ravel()]
    if any(c < 0 or c.bit_length() > bits for c in cells):
        raise ValueError(f"a cell number does not fit in {bits} bits")
    return np.array([[float(ch) for ch in format(c, f"0{bits}b")] for c in cells]).reshape(len(cells), bits)
""",
    # balanced accuracy from the four counts of a confusion matrix
    "q5": """def balanced_accuracy(predicted, truth):
    t = np.asarray(truth, dtype=bool).ravel()
    c = (np.asarray(predicted) > 0).ravel()
    tn, fp, fn, tp = np.bincount(2 * t.astype(int) + c.astype(int), minlength=4)
    return float(0.5 * tp / (tp + fn) + 0.5 * tn / (tn + fp))
""",
    # another construction: a bump (an up-step and a down-step) per stripe, at the analytic edges
    # n P and n P + J_w of the coordinate across the joists, with one fixed steepness
    "q6": """def stripe_weights(layout, size=(100, 100)):
    w, h = int(size[0]), int(size[1])
    P, s = layout.spacing + layout.width, 50.0
    corners = layout.across(np.array([0.0, w, 0.0, w]), np.array([0.0, 0.0, h, h]))
    stripes = np.arange(np.floor(corners.min() / P) - 1, np.ceil(corners.max() / P) + 1)
    edges, v = [], []
    for n in stripes:
        lo, hi = n * P, n * P + layout.width
        if hi < corners.min() or lo > corners.max():
            continue
        edges += [lo, hi]
        v += [1.0, -1.0]
    edges, v = np.array(edges), np.array(v)
    fx = np.sin(layout.angle) * (np.arange(w) + 0.5)
    fy = np.cos(layout.angle) * (np.arange(h) + 0.5)
    A = s * np.hstack([np.tile(fx, (len(edges), 1)), np.tile(fy, (len(edges), 1))])
    b = s * (layout.offset - edges)
    return A, b, v, -1.0
""",
    # the bits counted by brute force instead of reasoned out
    "q7": """rows = np.arange(100)
bits_that_matter = {}
for period in (8, 12, 32):
    label = JoistLayout(spacing=period - 2.0, width=2.0).is_joist(0.0, rows + 0.5)
    flips = [rows ^ (1 << bit) for bit in range(7)]
    bits_that_matter[period] = sum(bool(np.any(label[f < 100] != label[f[f < 100]])) for f in flips)
""",
}

WRONG = {
    # Verified against the set before this change (git show bb21783:solutions/06_joist_network.ipynb,
    # built with msslam_teach.grading.assign into an autograder and graded): q4 scored 3/3, since its
    # visible and hidden tests only ever ended early or ended with the best epoch last.
    "question": "q4",
    "idea": "when training runs its whole budget without stopping early, the weights of the last epoch are the ones kept",
    "answer": """def early_stop(val, patience, min_delta=0.0):
    val = np.asarray(val, dtype=float)
    best, best_val = 0, val[0]
    for e in range(1, len(val)):
        if val[e] < best_val - min_delta:
            best, best_val = e, val[e]
        if e - best >= patience:
            return e, best
    return len(val) - 1, len(val) - 1
""",
}
