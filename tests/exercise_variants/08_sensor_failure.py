"""Exercise set 8 (when sensors fail): answers the hidden tests must judge by their idea.

REASONING: q4 asks, by hand, for the chance of a false alarm over a run of suspicious steps,
the smallest patience that makes it rare and the detection delay that patience costs (graded
by the three numbers, recomputed in the test).

ALTERNATIVES: correct answers by other methods than the key's.
* q2 computes the squared errors with ``np.linalg.norm`` and splits with ``np.split``.
* q3 finds the converged step without a Python loop: a moving sum of the "good" steps
  (``np.convolve``) marks every start of ``hold`` good steps in a row.

WRONG: the student believed that the detector's quiet steps (``quiet``, earlier ``cooldown``)
are counted in steps *with a ratio*, so a step with NaN (nothing expected) does not use one up
and the quiet window stretches over it. The library's detector is quiet for a number of steps,
NaN or not. Verified against the old tests: the master of commit bb21783 (``git show
bb21783:solutions/08_sensor_failure.ipynb``, with that commit's library on the path, where the
settings were called ``consecutive`` and ``cooldown``) was built into an autograder with
``msslam_teach.grading.build_autograder`` and this idea, written with the old names, put into
its solved notebook; it scored q1 4/4 there (the old tests' quiet windows hold no NaN, and the
two real kidnapped runs they compare with have none there either). Under the new tests it scores
q1 2/4: it fails the hidden tests with NaN steps inside the quiet window (the hand-made cases
and the 200 random series compared with the library's FeatureMissDetector).
"""

REASONING = ["q4"]

ALTERNATIVES = {
    "q2": """def split_mse(estimates, truth, fail_step):
    est = np.asarray(estimates, dtype=float)
    tru = np.asarray(truth, dtype=float)
    sq = np.linalg.norm(est[:, :2] - tru[:, :2], axis=1) ** 2
    if not (isinstance(fail_step, (int, np.integer)) or float(fail_step).is_integer()) or not 0 < int(fail_step) < len(sq):
        raise ValueError(f"fail_step {fail_step!r} must split the {len(sq)} steps into two non-empty parts")
    before, after = np.split(sq, [int(fail_step)])
    return float(np.mean(before)), float(np.mean(after))
""",
    "q3": """def steps_to_converge(errors, kidnap_step, tolerance=5.0, hold=3):
    good = (np.asarray(errors, dtype=float) < tolerance).astype(int)
    if good.size < hold:
        return float("nan")
    runs = np.convolve(good, np.ones(int(hold), dtype=int), mode="valid")   # runs[t] = good steps in t..t+hold-1
    starts = np.flatnonzero(runs == hold)
    starts = starts[starts >= int(kidnap_step)]
    return float(starts[0] - kidnap_step) if starts.size else float("nan")
""",
}

WRONG = {
    "question": "q1",
    "idea": "the quiet steps after a detection are counted in steps with a ratio, so NaN steps do not use them up",
    "answer": """def detect_kidnap(ratios, threshold, patience, quiet=0):
    detections, run, quiet_left = [], 0, 0
    for step, ratio in enumerate(np.asarray(ratios, dtype=float)):
        if np.isnan(ratio):
            continue
        if quiet_left > 0:
            quiet_left -= 1
            continue
        run = run + 1 if ratio > threshold else 0
        if run >= patience:
            detections.append(step)
            run = 0
            quiet_left = quiet
    return detections
""",
}
