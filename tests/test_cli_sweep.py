"""Sweeps stream their seeds (few in flight, a cap checked in one place), show progress on stderr,
and one definition of convergence serves the library, the CLI and chapter 5's scores."""

import itertools
import json
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from msslam_teach import metrics
from msslam_teach.cli import main
from msslam_teach.errors import UserError
from msslam_teach.experiments.sweep import MAX_SEEDS, check_seed_count, seed_list, sweep


class InFlight:
    """A task that records how many calls run or wait at once."""

    def __init__(self):
        self.lock = threading.Lock()
        self.started = 0
        self.finished = 0
        self.most = 0

    def __call__(self, seed):
        with self.lock:
            self.started += 1
            self.most = max(self.most, self.started - self.finished)
        time.sleep(0.002)
        with self.lock:
            self.finished += 1
        return {"value": float(seed % 7)}


class Submissions:
    """An executor wrapper that counts futures submitted and not yet collected (their result() not yet asked for)."""

    def __init__(self, pool):
        self.pool = pool
        self._max_workers = pool._max_workers
        self.submitted = 0
        self.collected = 0
        self.most = 0

    def submit(self, fn, *a):
        self.submitted += 1
        self.most = max(self.most, self.submitted - self.collected)
        future = self.pool.submit(fn, *a)
        outer = self

        class Collected:
            def result(self, timeout=None):
                outer.collected += 1
                return future.result(timeout)

            def cancel(self):
                return future.cancel()

        return Collected()


def test_a_sweep_keeps_only_twice_the_workers_in_flight():
    task = InFlight()
    with ThreadPoolExecutor(2) as pool:
        ex = Submissions(pool)
        res = sweep(task, range(300), executor=ex)
    assert ex.most == 4 and task.most <= 4  # 2 workers: never more than 4 submitted and not yet collected
    assert res.seeds == list(range(300)) and [r["seed"] for r in res.rows] == list(range(300))
    assert res.summary["value"]["mean"] == pytest.approx(np.mean([s % 7 for s in range(300)]))


def test_the_seed_cap_is_checked_in_one_place_before_any_list_is_built():
    assert check_seed_count(MAX_SEEDS) == MAX_SEEDS
    for bad in (0, MAX_SEEDS + 1, 10**9, -3):
        with pytest.raises(UserError, match=r"^--seeds .*expected a number of seeds from 1 to 10,000"):
            check_seed_count(bad)
    with pytest.raises(UserError, match="10,000"):
        seed_list(itertools.count())  # endless: refused after reading one seed past the cap
    with pytest.raises(UserError, match="10,000"):
        sweep(lambda s: {"x": 1.0}, range(10**12), executor="serial")
    assert seed_list(3, first=5) == [5, 6, 7]
    with pytest.raises(UserError, match="every seed must be a whole number >= 0"):
        seed_list([1, -2])


def test_the_library_tables_refuse_an_absurd_count_at_once():
    from msslam_teach.experiments.slam_runs import kidnap_trials, table

    with pytest.raises(UserError, match="10,000"):
        table("6.1", 10**9, executor="serial")
    with pytest.raises(UserError, match="10,000"):
        kidnap_trials(10**9, executor="serial")


def test_progress_goes_to_stderr_and_json_stays_clean(capsys):
    assert main(["localize", "--sensors", "joist,light", "--seeds", "2", "--progress", "--json"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["config"]["seeds"] == [0, 1]
    # the bar counts the two seeds; tqdm's rate limit may skip its last refresh (2/2), never its first
    assert "seeds" in out.err and "0/2" in out.err
    assert main(["localize", "--sensors", "joist,light", "--seeds", "2", "--no-progress", "--json"]) == 0
    assert capsys.readouterr().err == ""


def test_bench_is_a_table_with_units_and_progress(capsys):
    assert main(["bench", "--only", "world", "--quick", "--progress"]) == 0
    out = capsys.readouterr()
    lines = out.out.splitlines()
    assert lines[1].split() == ["benchmark", "figure", "value"]
    scan = next(x for x in lines if "scan_seconds" in x)
    assert scan.split()[-1] in ("µs", "ms") and "{" not in out.out
    assert any(x.split()[-1] == "/s" for x in lines if "ray_casts_per_second" in x)
    # the bar names the benchmark it runs (its last refresh may be skipped by tqdm's rate limit)
    assert "bench" in out.err and "world" in out.err


def test_bench_units_follow_the_names():
    from msslam_teach.bench import _show, format_table, unit

    assert [unit(n) for n in ("scan_seconds", "median_s", "rtt_ms_median", "steps_per_second_100", "ratio_1e4_over_1e2", "grid_accuracy", "walls")] == [
        "s",
        "s",
        "ms",
        "/s",
        "×",
        "fraction",
        "",
    ]
    assert _show(0.0005, "s") == "500 µs" and _show(0.25, "s") == "250 ms" and _show(2.5, "s") == "2.5 s" and _show(123456.0, "/s") == "123,456 /s"
    text = format_table({"machine": {"python": "3.11"}, "pf": {"step_seconds": {"100": 0.002}}})
    assert "step_seconds.100" in text and "2 ms" in text


def test_one_definition_of_convergence():
    e = np.array([9.0, 4.0, 4.0, 9.0, 4.0, 4.0, 4.0, 9.0])
    assert metrics.converged_index(e) == 4 and metrics.converged_step(e) == 5
    assert metrics.converged_index(e, start=5) is None  # 5, 6 then 9: only two in a row
    assert metrics.converged_index([1.0, 1.0]) is None  # a run that ends too soon cannot show it
    assert (metrics.CONVERGENCE_TOLERANCE, metrics.CONVERGENCE_HOLD, metrics.CONVERGENCE_WITHIN) == (5.0, 3, 20)


def test_chapter_5_and_the_kidnap_scores_use_the_same_rule():
    from msslam_teach.localization.kidnap import recovery_steps
    from msslam_teach.slam.robustness import kidnap_outcome

    rng = np.random.default_rng(4)
    for _ in range(200):
        e = rng.choice([1.0, 9.0], size=int(rng.integers(3, 30)), p=[0.6, 0.4])
        k = int(rng.integers(0, e.size))
        i = metrics.converged_index(e, start=k)
        assert recovery_steps(e, k, [])["reconverge_delay"] == (None if i is None else i - k)
        truth = np.zeros((e.size, 3))
        est = np.column_stack([e, np.zeros(e.size), np.zeros(e.size)])
        o = kidnap_outcome(est, truth, k, [k])
        assert np.isnan(o["steps_to_converge"]) if i is None else o["steps_to_converge"] == i - k


def test_the_cli_counts_convergence_by_that_rule(capsys):
    assert main(["localize", "--method", "pf", "--unknown-start", "--seed", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    from msslam_teach.experiments.simulate import simulate_run

    r = simulate_run("default", ("ir", "joist", "light", "compass"), 3, "pf", method_options={"unknown_start": True})
    err = metrics.position_errors(r.estimates, r.truth)
    assert out["converged_step"] == metrics.converged_step(err)
    assert out["converged_means"] == "position error under 5 in for 3 steps in a row"
