from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from fracpd_ros.core import Law, step_metrics
from fracpd_ros.core.metrics import STEP_GRID_AD
from fracpd_ros.tuning import MapGrid, StepMap, TuningError, compute_map, evaluate
from fracpd_ros.tuning.maps import INDEXES

RANDOM_POINTS = 200


def paper_grid_points(rng: np.random.Generator) -> list[tuple[Law, float, float]]:
    points = []
    for law in (Law.PD_MU, Law.PDD_HALF):
        grid = MapGrid.regular(law)
        first = rng.choice(grid.first, RANDOM_POINTS // 2)
        second = rng.choice(grid.second, RANDOM_POINTS // 2)
        points += [(law, float(a), float(b)) for a, b in zip(first, second, strict=True)]
    return points


def test_map_values_agree_with_the_exact_core_at_200_random_paper_grid_points() -> None:
    points = paper_grid_points(np.random.default_rng(2020))
    tunings = [MapGrid.regular(law).tuning(a, b) for law, a, b in points]
    fast = evaluate(tunings, workers=2)
    worst = dict.fromkeys(INDEXES, 0.0)
    for i, tuning in enumerate(tunings):
        exact = step_metrics(tuning)
        assert (fast.stable[i], fast.settled[i]) == (exact.stable, exact.settled), tuning
        for name in INDEXES:
            ours, core = getattr(fast[i], name), getattr(exact, name)
            assert np.isnan(ours) == np.isnan(core), (tuning, name)
            if np.isnan(core):
                continue
            if name in ("settling_time", "rise_time"):
                deviation = abs(ours - core) / STEP_GRID_AD  # in time steps
            else:
                deviation = abs(ours - core) / max(abs(core), 1e-12)
            worst[name] = max(worst[name], deviation)
    # Times within one step of the 0.01 grid, overshoot and energy within 1 %.
    assert worst["settling_time"] <= 1.0
    assert worst["rise_time"] <= 1.0
    assert worst["overshoot_pct"] <= 0.01
    assert worst["settling_energy"] <= 0.01
    # Several of the drawn points are unstable or unsettled, so the masks were exercised.
    assert not np.all(fast.stable & fast.settled)


def test_paper_grids_have_the_papers_size() -> None:
    assert MapGrid.regular("pd_mu").shape == (201, 161)
    grid = MapGrid.regular("pdd_half")
    assert grid.shape == (201, 161)
    assert grid.names == ("zeta", "psi")
    assert grid.first[80] == 0.8
    assert grid.second[-1] == 8.0


def test_coarse_map_masks_and_save_load(tmp_path: Path) -> None:
    grid = MapGrid.regular("pd_mu", 0.5, 2.0)  # μ 0, 0.5, …, 2 × φ 0, 2, …, 8
    one = compute_map(grid, workers=1)
    two = compute_map(grid, workers=2)
    for name in INDEXES:
        assert_array_equal(getattr(one, name), getattr(two, name))
    # φ = 0, μ = 0 and μ = 2 are undamped: unstable, all four indexes undefined.
    unstable = ~one.stable
    assert_array_equal(unstable[:, 0], True)
    assert_array_equal(unstable[[0, -1], :], True)
    for name in INDEXES:
        assert np.all(np.isnan(getattr(one, name)[unstable]))
    # (The rise time is NaN too where θ_ad is above 10 % at the first sample, μ = 1.5.)
    for name in ("settling_time", "overshoot_pct", "settling_energy"):
        assert np.all(np.isfinite(getattr(one, name)[one.settled]))
    unsettled = one.stable & ~one.settled
    assert np.all(np.isnan(one.settling_time[unsettled]))
    assert np.all(np.isnan(one.settling_energy[unsettled]))
    path = tmp_path / "map.npz"
    one.save(path)
    loaded = StepMap.load(path)
    assert loaded.grid.law is Law.PD_MU
    assert_array_equal(loaded.grid.second, grid.second)
    for name in (*INDEXES, "stable", "settled"):
        assert_array_equal(getattr(loaded, name), getattr(one, name))
    assert one.simulations_per_s > 0


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: MapGrid.regular("pd_mu", 0.0, 0.05), r"mu step=0.0: must be in \(0, 2\]"),
        (lambda: MapGrid.regular("pdd_half", 0.01, 9.0), r"psi step=9.0: must be in \(0, 8\]"),
        (lambda: MapGrid.regular("pd"), "maps exist for pd_mu, pdd_half"),
        (lambda: MapGrid(Law.PD_MU, np.array([]), np.array([1.0])), "mu: must be a non-empty"),
        (lambda: MapGrid(Law.PD_MU, np.array([0.5]), np.array([-1.0])), "phi: grid values"),
        (lambda: MapGrid(Law.PD_MU, np.array([0.5, 2.5]), np.array([1.0])), "outside"),
        (lambda: MapGrid(Law.PDD_HALF, np.array([1.0, 0.5]), np.array([1.0])), "increasing"),
        (lambda: evaluate([]), "the grid is empty"),
        (lambda: compute_map(MapGrid.regular("pd_mu", 1.0, 4.0), workers=0), "workers=0"),
    ],
)
def test_bad_grids_are_clear_errors(make: Callable[[], object], message: str) -> None:
    with pytest.raises(TuningError, match=message):
        make()


def test_map_arrays_must_match_the_grid() -> None:
    grid = MapGrid.regular("pd_mu", 1.0, 4.0)
    good, bad = np.zeros((3, 3)), np.zeros((2, 2))
    with pytest.raises(TuningError, match=r"rise_time: shape \(2, 2\) does not match the grid"):
        StepMap(grid, good, bad, good, good, good.astype(bool), good.astype(bool))
