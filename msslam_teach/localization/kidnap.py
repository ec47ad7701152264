"""Noticing that the robot was carried away (thesis App. C.2, "Kidnapped Robot"): the kidnap detectors.

The thesis detects a kidnapping when what the robot observes stops matching
what its estimate says it should observe, for several steps in a row (one
bad step is noise, not a kidnapping), and recovers by scattering new
particles over the map in proportion to the sensors' probability map.

**One convention for every detector.** Each step a detector measures its
*evidence* of a kidnapping, a number in [0, 1]. A step is *suspicious*
when the evidence **exceeds** ``threshold``; ``patience`` suspicious steps
in a row are a kidnapping; for ``quiet`` steps after a restart no alarm is
raised. These three settings are :class:`DetectorConfig`, the shape every
detector's settings share; each detector adds its own.

The family:

* :class:`LikelihoodRatioDetector` (:class:`LikelihoodRatioConfig`), the
  particle filter's (chapter 5). It measures, per sensor,

      ratio_s = (Σ_i w_i ℓ_s(x_i)) / baseline_s,

  the likelihood the current particle cloud gives the new reading of sensor
  ``s``, relative to the level that sensor normally reaches while the filter
  is on track (an exponential moving average over the healthy steps). The
  step's ratio is the geometric mean over the sensors that had an opinion,
  and the evidence is its *drop*, ``1 - ratio``: a step is suspicious when
  the drop exceeds ``threshold`` (or one sensor's drop exceeds
  ``sensor_threshold``). This is the idea of Augmented MCL (Thrun et al.,
  *Probabilistic Robotics*, Table 8.3).
* :class:`FeatureMissDetector` (:class:`FeatureMissConfig`), FastSLAM's
  (chapter 8), the thesis' own: the evidence is the fraction of the
  expected features that were missed (App. C.2, "the ratio between observed
  features and expected observed features"); it runs inside the FastSLAM
  hook :class:`msslam_teach.slam.robustness.KidnapMonitor`, which also
  recovers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from msslam_teach import checks
from msslam_teach.localization.particles import weighted_sum
from msslam_teach.metrics import kidnap_recovery


@dataclass(frozen=True)
class DetectorConfig:
    """The settings every kidnap detector shares (the family's one convention).

    Parameters
    ----------
    threshold : float
        A step is suspicious when the detector's evidence of a kidnapping
        exceeds this, in (0, 1).
    patience : int
        Consecutive suspicious steps that make a kidnapping (thesis: "a count
        can ensure consecutive trials are all above a threshold").
    quiet : int
        Steps after a restart during which no alarm is raised.
    """

    threshold: float = 0.5
    patience: int = 1
    quiet: int = 0

    def __post_init__(self):
        checks.fraction("kidnap threshold", self.threshold)
        checks.whole("kidnap patience", self.patience, low=1)
        checks.whole("kidnap quiet", self.quiet, low=0)


@dataclass(frozen=True)
class LikelihoodRatioConfig(DetectorConfig):
    """Settings of the likelihood-ratio detector and the particle filter's recovery (App. C.2).

    Parameters
    ----------
    threshold : float
        A step is suspicious when the drop of the cloud's likelihood below
        its normal level, ``1 - ratio``, exceeds this, in (0, 1) (0.7: the
        likelihood fell below 30% of normal).
    sensor_threshold : float
        A step is also suspicious when any one sensor's drop exceeds this,
        in (0, 1]; 1 switches it off. A sensor that finds the whole cloud
        nearly impossible (an IR scan that matches nowhere near the
        particles) outweighs two that agree by chance (a joist and a
        bearing line both repeat across the room).
    patience : int
        Consecutive suspicious steps that make a kidnapping.
    quiet : int
        Steps after the start or a recovery during which suspicious steps
        raise no alarm (the cloud is still converging); they never lower
        the baseline.
    smoothing : float
        Rate of the baseline's moving average, in (0, 1].
    sensors : tuple of str
        Sensors whose ratios count: the ones that say where the robot is
        (a compass says nothing about a jump in position).
    keep : float
        Fraction of the old particles kept when recovering, in [0, 1): a
        false alarm then costs little, as the kept ones win again.
    """

    threshold: float = 0.7
    patience: int = 3
    quiet: int = 5
    sensor_threshold: float = 0.9
    smoothing: float = 0.1
    sensors: tuple = ("ir", "joist", "light")
    keep: float = 0.1

    def __post_init__(self):
        super().__post_init__()
        checks.fraction("kidnap sensor_threshold", self.sensor_threshold, high_open=False)
        checks.fraction("kidnap smoothing", self.smoothing, high_open=False)
        checks.fraction("kidnap keep", self.keep, low_open=False)
        object.__setattr__(self, "sensors", tuple(self.sensors))


@dataclass(frozen=True)
class FeatureMissConfig(DetectorConfig):
    """Settings of the feature-miss detector and FastSLAM's recovery (App. C.2).

    Parameters
    ----------
    threshold : float
        A step is suspicious when the missed fraction of the expected
        features exceeds this, in (0, 1).
    patience : int
        Steps in a row above the threshold before a kidnapping is declared
        (the thesis' count against false positives).
    quiet : int
        Steps after a detection before the detector may fire again.
    surprise : float
        A known-map sensor's feature counts as missed for a particle whose
        likelihood for the reading is below this (the models' likelihoods
        run from a small floor to about 1).
    map_feature_weight : float
        How many IR landmarks one known-map feature counts for. The IR map
        is learned and its corners are often not extracted (a scan without
        corners misses every expected landmark), while a known map is
        certain, so its features count more (3 by default).
    rule : str
        How the recovery map combines the sensors' probability maps:
        ``product`` (default: the cells where the sensors agree, the
        Venn-diagram view of thesis §5.1.3) or ``sum`` (the additive map of
        Alg. 5, which spends particles on cells only one sensor likes).
    map_sensors : tuple of str
        The sensors whose probability maps are combined (the thesis: joist
        and light; ``ir`` adds the map of the learned landmarks).
    heading_sigma : float
        Spread of the new particles' headings around the compass, rad.
    recover : bool
        Regenerate the particles on detection (False: only detect).
    """

    threshold: float = 0.6
    patience: int = 2
    quiet: int = 4
    surprise: float = 0.1
    map_feature_weight: float = 3.0
    rule: str = "product"
    map_sensors: tuple = ("joist", "light")
    heading_sigma: float = 0.05
    recover: bool = True

    def __post_init__(self):
        super().__post_init__()
        checks.non_negative("kidnap map_feature_weight", self.map_feature_weight)
        checks.fraction("kidnap surprise", self.surprise)
        checks.one_of("kidnap recovery rule", self.rule, ("sum", "product"))
        checks.non_negative("kidnap heading_sigma (rad)", self.heading_sigma)
        object.__setattr__(self, "map_sensors", tuple(self.map_sensors))


def cloud_likelihood(weights, likelihoods, total=None, complete=False) -> float:
    """``Σ_i w_i ℓ(x_i)``: how likely the cloud finds a reading (NaN entries skipped).

    Parameters
    ----------
    weights : (P,) array
        Normalised particle weights before this reading.
    likelihoods : (P,) array
        The sensor's likelihood at each particle; NaN = no opinion.
    total : float, optional
        ``weights.sum()`` if the caller has it already (one cloud scored
        against several sensors); it is not checked.
    complete : bool
        The caller knows ``likelihoods`` holds no NaN, so it is not looked
        for again (the particle filter learns it from its own NaN check).

    Returns
    -------
    float
        NaN if the sensor had no opinion anywhere.
    """
    w = np.asarray(weights, dtype=float)
    lk = np.asarray(likelihoods, dtype=float)
    if not complete:
        low = lk.min() if lk.size else 0.0
        complete = low == low  # the usual case, no NaN (a NaN makes the minimum NaN): no masking needed
    if complete:
        ws = w.sum() if total is None else total
        return weighted_sum(w, lk) / ws if ws > 0 else float("nan")
    ok = ~np.isnan(lk)
    if not ok.any():
        return float("nan")
    ws = w[ok].sum()
    if ws <= 0:
        return float("nan")
    return weighted_sum(w[ok], lk[ok]) / ws


class LikelihoodRatioDetector:
    """Watches the per-sensor observed/expected ratios and raises the alarm.

    Parameters
    ----------
    config : LikelihoodRatioConfig

    Attributes
    ----------
    baseline : dict
        The learned normal likelihood level of each sensor.
    ratio : float
        The last step's ratio (NaN when no counted sensor spoke).
    evidence : float
        The last step's evidence of a kidnapping, ``1 - ratio``.
    streak : int
        Suspicious steps in a row so far.
    """

    def __init__(self, config: LikelihoodRatioConfig | None = None):
        self.config = config or LikelihoodRatioConfig()
        if not isinstance(self.config, LikelihoodRatioConfig):
            raise ValueError(f"the likelihood-ratio detector needs a LikelihoodRatioConfig, got {type(self.config).__name__}")
        self.baseline: dict = {}
        self.reset()

    @property
    def evidence(self) -> float:
        return 1.0 - self.ratio

    def reset(self) -> None:
        """Start over after a (re)initialisation: stay quiet again, keep the baselines."""
        self.since_reset = 0
        self.streak = 0
        self.ratio = float("nan")

    def update(self, scores: dict) -> bool:
        """Feed one step's ``{sensor: cloud_likelihood}``; True when a kidnapping is detected.

        NaN scores (the sensor had no opinion) and sensors not in
        ``config.sensors`` are ignored. After a detection the streak starts
        again from zero.
        """
        cfg = self.config
        self.since_reset += 1
        ratios, fresh = [], {}
        for name, score in scores.items():
            if name not in cfg.sensors or score is None or not math.isfinite(score) or score <= 0:
                continue
            base = self.baseline.get(name)
            if base is not None:
                ratios.append(min(score / base, 1.0))
            fresh[name] = score
        # geometric mean of the ratios (plain floats: a handful of sensors)
        self.ratio = math.exp(sum(math.log(r) for r in ratios) / len(ratios)) if ratios else float("nan")
        # the evidence is the drop 1 - ratio; the worst sensor's drop is 1 - min(ratios)
        suspicious = bool(ratios) and (1.0 - self.ratio > cfg.threshold or 1.0 - min(ratios) > cfg.sensor_threshold)
        if not suspicious:
            # learn the normal level from healthy steps only (and a sensor's
            # first score, so there is a level to compare with)
            for name, score in fresh.items():
                base = self.baseline.get(name)
                self.baseline[name] = score if base is None else (1 - cfg.smoothing) * base + cfg.smoothing * score
            self.streak = 0
            return False
        for name, score in fresh.items():
            self.baseline.setdefault(name, score)
        if self.since_reset <= cfg.quiet:
            # still converging after a (re)start: suspicious steps do not count
            # yet, but they do not teach the baseline either, so a filter that
            # is still lost after the quiet steps is caught again
            return False
        self.streak += 1
        if self.streak >= cfg.patience:
            self.streak = 0
            return True
        return False


class FeatureMissDetector:
    """Counts the steps whose missed fraction of expected features exceeds the threshold (App. C.2).

    Parameters
    ----------
    config : FeatureMissConfig

    Attributes
    ----------
    evidence : list of float
        Missed / expected features at each step (NaN when nothing was expected).
    detections : list of int
        Steps at which a kidnapping was declared.
    """

    def __init__(self, config: FeatureMissConfig | None = None):
        self.config = config or FeatureMissConfig()
        if not isinstance(self.config, FeatureMissConfig):
            raise ValueError(f"the feature-miss detector needs a FeatureMissConfig, got {type(self.config).__name__}")
        self.evidence: list = []
        self.detections: list = []
        self._run = 0
        self._quiet_until = -1

    def update(self, step: int, missed: float, expected: float) -> bool:
        """Feed step ``step``'s missed and expected feature counts; True when a kidnapping is detected.

        A step with nothing expected (NaN evidence) and a step within
        ``quiet`` of the last detection neither count nor break the streak.
        """
        cfg = self.config
        evidence = missed / expected if expected > 0 else np.nan
        self.evidence.append(evidence)
        if step <= self._quiet_until or not np.isfinite(evidence):
            return False
        self._run = self._run + 1 if evidence > cfg.threshold else 0
        if self._run >= cfg.patience:
            self.detections.append(step)
            self._run = 0
            self._quiet_until = step + cfg.quiet
            return True
        return False


def recovery_steps(errors, kidnap_step: int, detected_steps, tolerance: float = 5.0, hold: int = 3) -> dict:
    """Score a kidnapped run: when the kidnapping was detected and when the filter re-converged.

    Parameters
    ----------
    errors : (T,) array
        Position error after each step (in); steps count from 0, like the
        simulator's ``step_index``.
    kidnap_step : int
        The simulator's kidnap step (the robot is moved at its start).
    detected_steps : sequence of int
        Steps (from 0) at which the filter raised the alarm.
    tolerance : float
        Error below which the filter counts as converged (in).
    hold : int
        Steps the error must stay below ``tolerance``.

    Returns
    -------
    dict
        ``detection_delay`` (steps from the kidnap to the first alarm at or
        after it, None if none), ``false_alarms`` (alarms before it),
        ``reconverge_delay`` (steps from the kidnap to the first step that
        starts ``hold`` steps under ``tolerance``, None if never).
    """
    return kidnap_recovery(errors, kidnap_step, detected_steps, tolerance=tolerance, hold=hold)  # the one score (msslam_teach.metrics)


__all__ = [
    "DetectorConfig",
    "LikelihoodRatioConfig",
    "LikelihoodRatioDetector",
    "FeatureMissConfig",
    "FeatureMissDetector",
    "cloud_likelihood",
    "recovery_steps",
]
