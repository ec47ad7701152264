"""Answers the hidden tests of exercise set 7b must judge by their idea.

The wrong idea (q3): score a reading by the learned cell's own log density,
without dividing by the prior's. It has NaN where it should and ranks two
read cells the right way round, so the visible test passes it (checked by
grading the solved notebook with this answer put in: the visible test of q3
passes, the hidden ones fail). It is wrong because the filter fuses a NaN as
factor 1: a matching cell whose density is below 1 then loses to a particle
that strayed into a cell it never read.
"""

REASONING = ["q4"]

ALTERNATIVES = {
    # q1: the normalized density from SciPy, on the poses one row at a time through the field
    "q1": """from scipy.stats import norm


def field_weight(z, poses, field, sigma):
    xy = np.atleast_2d(np.asarray(poses, dtype=float))[:, :2]
    return norm.pdf(z, loc=field.value(xy[:, 0], xy[:, 1]), scale=sigma)
""",
    # q2: counts, sums and sums of squares instead of Welford's running mean
    "q2": """class CellMaps:
    def __init__(self, particles, n_cells):
        self.stats = np.zeros((3, particles, n_cells))   # count, sum, sum of squares

    def update(self, cells, z):
        rows = np.arange(self.stats.shape[1])
        np.add.at(self.stats, (slice(None), rows, np.asarray(cells)), np.array([1.0, z, z * z])[:, None])

    def mean_var(self):
        n, s, q = self.stats
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = s / n
            var = np.maximum(q / n - mean**2, 0.0)
        return mean, var

    def resample(self, index):
        self.stats = self.stats[:, index].copy()
""",
}

WRONG = {
    "question": "q3",
    "idea": "a learned cell scores a reading by its own log density; NaN for unread cells is then enough",
    "answer": """def log_score(z, mean, var, count, sigma, prior):
    count = np.asarray(count, dtype=float)
    seen = count > 0
    n = np.where(seen, count, 1.0)
    s2 = (n * np.where(seen, var, 0.0) + sigma**2) / (n + 1) * (1 + 1 / n)
    mu = np.where(seen, mean, 0.0)
    return np.where(seen, -0.5 * ((z - mu) ** 2 / s2 + np.log(2 * np.pi * s2)), np.nan)
""",
}
