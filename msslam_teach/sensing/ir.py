"""The IR corner sensor model (thesis §5.1.3.1, Alg. 4).

Corners are extracted from the scan (§2.1.2.3, :mod:`.corners`). A robot at
pose ``p`` would put the detected corner ``k`` (robot frame ``c_k``, range
``d_k``, beam direction ``phi_k``) at ``p_xy + R(theta) c_k``. Alg. 4 scores the
pose by a 2-D Gaussian between that point and every map corner ``m``:

    w(p) = floor + (1/K) sum_k sum_m exp(-1/2 [(e . u_k / s_along(d_k))^2
                                                + (e . n_k / s_across(d_k))^2]),
    e = p_xy + R(theta) c_k - m,

with ``u_k`` along the beam (``theta + phi_k``), ``n_k`` across it, and both
sigmas linear in range (the distance error along the beam, the angular error
across it). Each Gaussian peaks at 1 and the sum is divided by the number of
detected corners, so a pose where every detected corner lands on a map
corner scores about 1.

On a grid the map is the same sum seen from the robot's side: the Gaussian of
pair ``(k, m)`` is centred on the robot position ``m - R(theta) c_k``. The fast
path splats every pair's Gaussian onto a window of cells around that centre
(5 sigma) with one vectorized ``bincount`` per detected corner (over all map
corners and headings at once), instead of evaluating every pair at every
cell.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from msslam_teach.sensing._config import fraction, positive
from msslam_teach.sensing.base import GridSpec, SensorModel, as_generator, check_count, check_grid, check_poses, finite_number
from msslam_teach.sensing.corners import METHODS, extract_corners

_CHUNK = 200_000  # pose x pair elements per block when evaluating on poses
_POSE_MAJOR = 512  # from this many poses on, the pairs are laid out pose-major
_CHUNK_POSE_MAJOR = 32_768  # elements per block then (a few hundred kB: stays in cache)


@dataclass(frozen=True)
class IRConfig:
    """Settings of the IR probability map (thesis Alg. 4).

    Parameters
    ----------
    along0, along_slope : float
        Sigma along the beam, ``along0 + along_slope * d`` (in; in per in).
    across0, across_slope : float
        Sigma across the beam, ``across0 + across_slope * d``.
    floor : float
        Likelihood added everywhere (a detected corner may be spurious), in [0, 1).
    corner_method : str
        Corner extractor, ``window`` or ``split_merge`` (§2.1.2.3).
    truncate : float
        Grid fast path: each Gaussian is evaluated out to this many sigmas.
    """

    along0: float = 1.5
    along_slope: float = 0.01
    across0: float = 1.5
    across_slope: float = 0.035
    floor: float = 0.02
    corner_method: str = "split_merge"
    truncate: float = 5.0

    def __post_init__(self):
        for name in ("along0", "across0", "truncate"):
            positive(f"ir.{name}", getattr(self, name))
        for name in ("along_slope", "across_slope"):
            positive(f"ir.{name}", getattr(self, name), allow_zero=True)
        fraction("ir.floor", self.floor)
        if self.corner_method not in METHODS:
            raise ValueError(f"ir.corner_method {self.corner_method!r} is not known; expected one of {', '.join(METHODS)}")


_LOWEST_EXPONENT = -700.0
"""Exponents below this are raised to it before ``np.exp`` (see :func:`_exp_in_place`)."""


def _exp_in_place(g: np.ndarray) -> np.ndarray:
    """``exp(max(g, -700))`` into ``g``: the Gaussians of far-apart pairs, cheaply.

    Most (pose, detected corner, map corner) pairs are far apart, so many
    exponents are hugely negative. NumPy's vectorized ``exp`` handles
    results down to about ``exp(-700)`` (1e-304); below that it drops to a
    slow scalar path, up to 70 times slower per element for results that
    are subnormal (exponents -746 to -708) and 10 times for results that
    underflow to 0. Raising those exponents to -700 first keeps every
    element on the fast path.

    The change is far below anything a weight can show. A pair's
    contribution becomes at most 1e-304 instead of a smaller number or 0.
    Added to a sum of 1e-288 or more it vanishes in the rounding, and a
    sum smaller than that vanishes when the weight's floor (0.02 by
    default) is added. So for any floor above about 1e-250 the weights are
    bit for bit those of the plain ``np.exp`` (the tests check it). With a
    zero floor, a pose that no corner explains scores about 1e-304 instead
    of exactly 0: still nothing against any pose that explains a corner.
    NaN stays NaN.
    """
    np.maximum(g, _LOWEST_EXPONENT, out=g)
    return np.exp(g, out=g)


class IRCornerModel(SensorModel):
    """IR scan → corners → sum of 2-D Gaussians against the map corners (Alg. 4).

    Parameters
    ----------
    world : WorldMap
        Its ``corners`` (M, 2) are the known map features ``{m | x, y}``.
    config : IRConfig
    map_corners : (M, 2) array, optional
        Use these corners instead of the world's (e.g. a learned map).
    """

    sensor = "ir"

    def __init__(self, world, config: IRConfig | None = None, map_corners=None):
        self.world = world
        self.config = config or IRConfig()
        mc = world.corners if map_corners is None else map_corners
        self.map_corners = np.asarray(mc, dtype=float).reshape(-1, 2)

    @classmethod
    def from_world(cls, world, noise=None, **overrides) -> IRCornerModel:
        """The model with the thesis' noise (``noise.ir_sigma`` sets the range part of sigma along)."""
        cfg = IRConfig(**overrides)
        if noise is not None and "along0" not in overrides:
            cfg = replace(cfg, along0=0.5 + float(noise.ir_sigma))
        return cls(world, cfg)

    # -- corners ----------------------------------------------------------
    def corners(self, reading) -> np.ndarray:
        """Detected corners in the robot frame, ``(K, 2)``."""
        self._check_reading(reading)
        return extract_corners(reading.data, method=self.config.corner_method)  # validates the scan

    def _sigmas(self, corners):
        d = np.hypot(corners[:, 0], corners[:, 1])
        cfg = self.config
        return cfg.along0 + cfg.along_slope * d, cfg.across0 + cfg.across_slope * d, np.arctan2(corners[:, 1], corners[:, 0])

    # -- weight -----------------------------------------------------------
    def weight(self, reading, poses) -> np.ndarray:
        """Alg. 4 at each pose: ``(P,)``, NaN if the scan shows no corner."""
        poses = check_poses(poses)
        c = self.corners(reading)
        return self._weight_corners(c, poses)

    def _form_constants(self, corners):
        """Per detected corner: ``-1/(2 s_along^2)``, ``-1/(2 s_across^2)``,
        ``1/s_across^2 - 1/s_along^2`` (K,) and the beam direction ``phi`` (K,).

        The few corners' constants are Python floats (the same IEEE
        operations as on arrays: ``s**2`` is ``s * s``), not a dozen NumPy
        calls on arrays of one or two elements.
        """
        cfg = self.config
        ha, hc, dca = [], [], []
        for d in np.hypot(corners[:, 0], corners[:, 1]).tolist():
            sa = cfg.along0 + cfg.along_slope * d
            sc = cfg.across0 + cfg.across_slope * d
            ia, ic = 1.0 / (sa * sa), 1.0 / (sc * sc)
            # -0.5 (a ia + b ic) = a (-0.5 ia) + b (-0.5 ic) and -(a (ia - ic)) = a (ic - ia)
            # exactly (halving and negation commute with rounding)
            ha.append(-0.5 * ia)
            hc.append(-0.5 * ic)
            dca.append(ic - ia)
        return np.array(ha), np.array(hc), np.array(dca), np.arctan2(corners[:, 1], corners[:, 0])

    def _weight_corners(self, c, poses):
        P, K, M = len(poses), len(c), len(self.map_corners)
        if K == 0 or M == 0:
            return np.full(P, np.nan)
        ha, hc, dca, phi = self._form_constants(c)
        mx, my = self.map_corners[:, 0], self.map_corners[:, 1]
        cx, cy = c[None, :, 0], c[None, :, 1]  # (1, K) against (B, 1) pose columns
        pose_major = P >= _POSE_MAJOR
        chunk = _CHUNK_POSE_MAJOR if pose_major else _CHUNK
        block = max(1, chunk // (K * M))
        out = np.empty(P) if P > block else None
        for lo in range(0, P, block):  # blocks of poses, to bound memory
            p = poses[lo : lo + block]
            x0, y0, th = p[:, 0:1], p[:, 1:2], p[:, 2:3]
            cos, sin = np.cos(th), np.sin(th)
            wx = x0 + cos * cx - sin * cy  # (B, K)
            wy = y0 + sin * cx + cos * cy
            psi = th + phi
            u = np.empty((2,) + psi.shape)  # (2, B, K): ux, uy (filled in place, cheaper than np.stack)
            np.cos(psi, out=u[0])
            np.sin(psi, out=u[1])
            # (e.u / s_along)^2 + (e.n / s_across)^2 as the quadratic form
            # qxx ex^2 + 2 qxy ex ey + qyy ey^2: its (B, K) coefficients are
            # cheap, and the (B, K, M) work shrinks to a few products
            qxy = u[0] * u[1]
            qxy *= dca  # -0.5 * 2 (ia - ic)
            u *= u  # ux^2, uy^2
            uh, uc = u * ha, u * hc
            qxx = uh[0] + uc[1]  # ux^2 ha + uy^2 hc
            qyy = uh[1] + uc[0]  # uy^2 ha + ux^2 hc
            if pose_major:
                # (K, M, B): every array operation runs along the poses (long,
                # contiguous) instead of along the M map corners (a dozen)
                wx, wy, qxx, qxy, qyy = (np.ascontiguousarray(a.T)[:, None, :] for a in (wx, wy, qxx, qxy, qyy))
                ex = wx - mx[:, None]  # (K, M, B)
                ey = wy - my[:, None]
            else:
                qxx, qxy, qyy = qxx[:, :, None], qxy[:, :, None], qyy[:, :, None]
                ex = wx[:, :, None] - mx  # (B, K, M)
                ey = wy[:, :, None] - my
            g = ex * ex
            g *= qxx
            ex *= ey  # ex is not needed any more: reuse its memory
            ex *= qxy
            g += ex
            ey *= ey
            ey *= qyy
            g += ey
            g = _exp_in_place(g)
            w = g.reshape(K * M, -1).sum(axis=0) if pose_major else g.sum(axis=(1, 2))
            w /= K
            w += self.config.floor
            if out is None:
                return w
            out[lo : lo + block] = w
        return out

    # -- the probability map ----------------------------------------------
    def likelihood_grid(self, reading, grid: GridSpec, heading: float | None = None) -> np.ndarray:
        """Alg. 4's probability map on ``grid`` (fast splatting path).

        Equal to :meth:`weight` at the cell centres up to the truncation at
        ``config.truncate`` sigmas (relative error < exp(-truncate^2 / 2)).
        """
        grid = check_grid(grid)
        self._check_heading(grid, heading)
        c = self.corners(reading)
        return self.map_from_corners(c, grid, heading)

    def map_from_corners(self, c, grid: GridSpec, heading=None) -> np.ndarray:
        """The probability map for already extracted robot-frame corners ``c`` (K, 2)."""
        c = np.asarray(c, dtype=float).reshape(-1, 2)
        K, M = len(c), len(self.map_corners)
        if K == 0 or M == 0:
            return np.full(grid.shape, np.nan)
        sa, sc, phi = self._sigmas(c)
        thetas = np.array([finite_number(heading, "heading")]) if grid.n_theta == 0 else grid.thetas
        T = len(thetas)
        total = np.zeros(T * grid.ny * grid.nx)
        for k in range(K):  # the few detected corners; each has its own window size
            total += self._splat(c[k], sa[k], sc[k], phi[k], thetas, grid)
        out = self.config.floor + total / K
        return out.reshape(grid.shape)

    def _splat(self, ck, sa, sc, phi, thetas, grid) -> np.ndarray:
        """Sum over map corners and headings of one detected corner's Gaussians,
        each evaluated on the cells within ``truncate`` sigmas of its centre."""
        T = len(thetas)
        th = thetas[:, None]  # (T, 1)
        cos, sin = np.cos(th), np.sin(th)
        # robot position that puts the detected corner on map corner m, (T, M)
        cx = self.map_corners[None, :, 0] - (cos * ck[0] - sin * ck[1])
        cy = self.map_corners[None, :, 1] - (sin * ck[0] + cos * ck[1])
        ux = np.broadcast_to(np.cos(th + phi), cx.shape)
        uy = np.broadcast_to(np.sin(th + phi), cx.shape)
        tk = np.broadcast_to(np.arange(T)[:, None], cx.shape)
        h = int(np.ceil(self.config.truncate * max(sa, sc) / grid.cell))
        off = np.arange(-h, h + 1)
        # pairs whose Gaussian lies wholly off the grid add nothing: drop them
        span = h * grid.cell
        keep = (cx > grid.x0 - span) & (cx < grid.x0 + grid.nx * grid.cell + span) & (cy > grid.y0 - span) & (cy < grid.y0 + grid.ny * grid.cell + span)
        flat = lambda a: a[keep][:, None, None]  # noqa: E731 - (pairs, 1, 1)
        cx, cy, ux, uy, tk = map(flat, (cx, cy, ux, uy, tk))
        ix = np.floor((cx - grid.x0) / grid.cell).astype(int) + off[None, None, :]  # (pairs, 1, W)
        iy = np.floor((cy - grid.y0) / grid.cell).astype(int) + off[None, :, None]  # (pairs, W, 1)
        ex = grid.x0 + (ix + 0.5) * grid.cell - cx
        ey = grid.y0 + (iy + 0.5) * grid.cell - cy
        ea = (ex * ux + ey * uy) / sa
        ec = (-ex * uy + ey * ux) / sc
        g = np.exp(-0.5 * (ea**2 + ec**2))
        inside = (ix >= 0) & (ix < grid.nx) & (iy >= 0) & (iy < grid.ny)
        idx = (tk * grid.ny + iy) * grid.nx + ix
        idx, g, inside = np.broadcast_arrays(idx, g, inside)
        return np.bincount(idx[inside], weights=g[inside], minlength=T * grid.ny * grid.nx)

    # -- candidates ---------------------------------------------------------
    def candidates(self, reading, n, rng, heading=None) -> np.ndarray:
        """Poses drawn from the sum of Gaussians: a random (detected, map)
        corner pair, then a Gaussian offset along / across its beam.

        Heading ``heading`` if given, else uniform. Uniform over the room if
        the scan shows no corner.
        """
        n = check_count(n)
        rng = as_generator(rng)
        c = self.corners(reading)
        th = rng.uniform(-np.pi, np.pi, n) if heading is None else np.full(n, finite_number(heading, "heading"))
        if len(c) == 0 or len(self.map_corners) == 0:
            return np.column_stack([rng.uniform(0, self.world.width, n), rng.uniform(0, self.world.height, n), th])
        sa, sc, phi = self._sigmas(c)
        k = rng.integers(0, len(c), n)
        m = rng.integers(0, len(self.map_corners), n)
        cos, sin = np.cos(th), np.sin(th)
        x = self.map_corners[m, 0] - (cos * c[k, 0] - sin * c[k, 1])
        y = self.map_corners[m, 1] - (sin * c[k, 0] + cos * c[k, 1])
        a = rng.normal(0.0, 1.0, n) * sa[k]
        b = rng.normal(0.0, 1.0, n) * sc[k]
        psi = th + phi[k]
        x = x + a * np.cos(psi) - b * np.sin(psi)
        y = y + a * np.sin(psi) + b * np.cos(psi)
        return np.column_stack([x, y, th])
