"""The issue's numbers to meet, against the values printed in the paper."""

import pytest

from fracpd_ros.core import Law
from fracpd_ros.paper import reference as ref
from fracpd_ros.paper.tables import Tables, energy_integral, gain_row, reduction_pct, reproduce


@pytest.fixture(scope="module")
def tables() -> Tables:
    return reproduce().computed


@pytest.mark.parametrize(("table", "printed"), [("table1", ref.TABLE1), ("table2", ref.TABLE2)])
def test_step_indexes_of_all_ten_sets(tables: Tables, table: str, printed: dict) -> None:  # type: ignore[type-arg]
    for key, (_, _, _, settling, rise) in printed.items():
        row = tables[table][key]  # type: ignore[literal-required]
        assert row["settling_time"] == pytest.approx(settling, rel=0.02), key
        assert row["rise_time"] == pytest.approx(rise, rel=0.04), key
        assert row["overshoot_pct"] == pytest.approx(13.5, abs=0.4), key


def test_table2_settling_energy(tables: Tables) -> None:
    for key, (*_, energy, _, _) in ref.TABLE2.items():
        assert tables["table2"][key]["settling_energy"] == pytest.approx(energy, rel=0.05), key


def test_table3_gains(tables: Tables) -> None:
    t3 = tables["table3"]
    assert t3["omega_n"] == pytest.approx(15.453, rel=5e-3)
    symbols = {"pd": ["Kp", "Kd"], "pdd_half": ["Kp", "Kd", "Khd"], "pd_mu": ["Kp", "Kfd", "mu"]}
    for law in ("pd", "pdd_half", "pd_mu"):
        printed = gain_row(ref.TABLE3_GAINS[Law(law)])
        assert list(t3[law]) == list(printed) == symbols[law]
        assert t3[law] == pytest.approx(printed, rel=5e-3), law


# The tolerances per model: relative, for e_max, e_mean, m_max, e_s.
TABLE4_TOLERANCES = {"CTS": (0.03, 0.15, 0.03, 0.03), "DTS": (0.08, 0.15, 0.10, 0.08)}


@pytest.mark.parametrize("model", ["CTS", "DTS"])
def test_table4(tables: Tables, model: str) -> None:
    for law, printed in ref.TABLE4[model].items():
        row = tables["table4"][model][law]
        for key, value, rel in zip(ref.TABLE4_KEYS, printed, TABLE4_TOLERANCES[model], strict=True):
            assert row[key] == pytest.approx(value, rel=rel), (law, key)


def test_dts_reductions_of_e_max_against_pd(tables: Tables) -> None:
    dts = tables["table4"]["DTS"]
    assert reduction_pct(dts, "pdd_half") == pytest.approx(-55.0, abs=5.0)
    assert reduction_pct(dts, "pd_mu") == pytest.approx(-53.0, abs=5.0)


def test_table4_energy_is_the_sample_sum_not_the_integral() -> None:
    integral = energy_integral("pd")
    printed = ref.TABLE4["CTS"]["pd"][3]
    assert integral / 0.006 == pytest.approx(printed, rel=0.03)
    assert integral == pytest.approx(0.134, rel=0.01)
