import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import Law, Tuning, step_metrics
from fracpd_ros.paper import reference as ref
from fracpd_ros.tuning import MapGrid, TuningError, compute_map, equal_overshoot_loci, tune
from fracpd_ros.tuning.loci import pd_overshoot_pct

TABLE1 = [(v[0], v[1]) for v in ref.TABLE1.values()]  # (μ, φ)
TABLE2 = [(v[1], v[0]) for v in ref.TABLE2.values()]  # (ψ, ζ)


def printed_sets_mean_overshoot() -> float:
    """The overshoot the ten printed sets have on average under the exact CTS (≈ 13.61 %)."""
    tunings = [Tuning.pd_mu(mu, phi) for mu, phi in TABLE1]
    tunings += [Tuning.pdd_half(zeta, psi) for psi, zeta in TABLE2]
    return float(np.mean([step_metrics(t).overshoot_pct for t in tunings]))


def deviations(target_pct: float) -> list[float]:
    """Relative deviation of the tuned φ (Table 1) and ζ (Table 2) from the printed ones."""
    out = [
        tune("pd_mu", fixed=mu, target_pct=target_pct).tuning.phi / phi - 1 for mu, phi in TABLE1
    ]
    out += [
        tune("pdd_half", fixed=psi, target_pct=target_pct).tuning.zeta / zeta - 1
        for psi, zeta in TABLE2
    ]
    return out


def test_the_tuner_reproduces_tables_1_and_2_within_2_percent() -> None:
    target = printed_sets_mean_overshoot()
    assert target == pytest.approx(13.61, abs=0.01)
    worst = max(abs(d) for d in deviations(target))
    assert worst < 0.02


def test_which_target_reproduces_the_tables_best() -> None:
    # "13.5 %" as printed and "as PD with ζ = 1" (13.53 %) both put a′ (μ = 0.8)
    # more than 2 % above φ = 3.75; the sets' own mean overshoot does best.
    as_pd = deviations(pd_overshoot_pct(1.0))
    printed = deviations(13.5)
    assert as_pd[0] > 0.02
    assert printed[0] > as_pd[0]
    assert max(abs(d) for d in as_pd[1:]) < 0.02
    # c′ and a″ are PD with ζ = 1 itself.
    assert as_pd[2] == pytest.approx(0.0, abs=1e-6)
    assert as_pd[5] == pytest.approx(0.0, abs=1e-6)


def test_tuned_set_meets_the_target_on_the_exact_cts() -> None:
    result = tune(Law.PDD_HALF, fixed=2.0, target_pct=13.5)
    assert result.tuning.psi == 2.0
    assert result.metrics.overshoot_pct == pytest.approx(13.5, abs=1e-4)
    assert step_metrics(result.tuning).overshoot_pct == result.metrics.overshoot_pct
    pd = tune("pd", target_pct=pd_overshoot_pct(0.6))
    assert pd.tuning.zeta == pytest.approx(0.6, rel=1e-6)


def test_a_given_set_is_taken_as_is() -> None:
    result = tune("pd_mu", fixed=0.8, free=3.75)
    assert result.tuning == Tuning.pd_mu(0.8, 3.75)
    assert result.target_pct is None
    assert result.metrics == step_metrics(Tuning.pd_mu(0.8, 3.75))


def test_an_unreachable_target_names_the_nearest_reachable_value() -> None:
    # PD^μ with μ = 1.9 adds mostly inertia: φ ≤ 8 cannot bring the overshoot below ~8.4 %.
    with pytest.raises(
        TuningError, match=r"out of reach.*nearest reachable value is 8\.4\d* % at phi = 8"
    ):
        tune("pd_mu", fixed=1.9, target_pct=2.0)
    # Reachable once the search goes further.
    assert tune("pd_mu", fixed=1.9, target_pct=8.0, search_max=12.0).tuning.phi > 8.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"law": "pd_mu", "fixed": 0.8, "target_pct": 0.0},
            r"overshoot=0.0 %: must be in \(0, 100\)",
        ),
        ({"law": "pd_mu", "fixed": 0.8, "target_pct": 100.0}, r"must be in \(0, 100\)"),
        ({"law": "pd_mu", "fixed": 0.8, "target_pct": math.nan}, r"must be in \(0, 100\)"),
        (
            {"law": "pd_mu", "fixed": 2.5, "target_pct": 10.0},
            r"mu=2.5: law pd_mu needs mu in \[0, 2\]",
        ),
        ({"law": "pdd_half", "fixed": -1.0, "target_pct": 10.0}, "psi=-1.0"),
        ({"law": "pdd_half", "target_pct": 10.0}, "psi=None"),
        ({"law": "pd", "fixed": 1.0, "target_pct": 10.0}, "has no fixed parameter"),
        ({"law": "pd_mu", "fixed": 0.8}, "give either phi or a target"),
        ({"law": "pd_mu", "fixed": 0.8, "free": 3.0, "target_pct": 10.0}, "not both"),
        ({"law": "pd_mu", "fixed": 0.8, "free": -3.0}, "phi=-3.0"),
        ({"law": "pid", "target_pct": 10.0}, "law='pid'"),
        ({"law": "pd", "target_pct": 10.0, "search_max": 0.0}, "search maximum"),
    ],
)
def test_bad_input_is_a_clear_error(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(TuningError, match=message):
        tune(**kwargs)  # type: ignore[arg-type]


def test_as_pd_zeta_needs_a_damped_pd() -> None:
    assert pd_overshoot_pct(1.0) == pytest.approx(100 * math.exp(-2), abs=1e-6)
    with pytest.raises(TuningError, match=r"zeta=0\.0"):
        pd_overshoot_pct(0.0)


def test_loci_from_a_coarse_map_have_the_target_overshoot() -> None:
    # ψ = 0, 0.5, …, 2 are Table 2's; ζ is solved between the map's 0.1-steps.
    step_map = compute_map(MapGrid.regular("pdd_half", 0.1, 0.5), workers=2)
    loci = equal_overshoot_loci(step_map, (1.0, 1.4), workers=2)
    assert [locus.pd_zeta for locus in loci] == [1.0, 1.4]
    as_pd_1 = loci[0]
    assert as_pd_1.free[0] == pytest.approx(1.0, abs=1e-6)  # ψ = 0 is PD
    zetas = np.array([zeta for _, zeta in TABLE2])
    assert_allclose(as_pd_1.free[:5], zetas, rtol=0.02)
    for psi, zeta in zip(as_pd_1.fixed[::4], as_pd_1.free[::4], strict=True):
        if np.isfinite(zeta):
            overshoot = step_metrics(Tuning.pdd_half(float(zeta), float(psi))).overshoot_pct
            assert overshoot == pytest.approx(as_pd_1.target_pct, abs=1e-4)
