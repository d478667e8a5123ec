import pytest
from numpy.testing import assert_allclose

from fracpd_ros.aliases import ParameterValue
from fracpd_ros.core import CoreError, Gains, Law, StepSetPoint, TrapezoidalProfile
from fracpd_ros.loop.parameters import (
    CONTROLLER_PARAMETERS,
    SIMULATOR_PARAMETERS,
    TRAJECTORY_PARAMETERS,
    CommandType,
    Mode,
    controller_settings,
    defaults,
    override_argument,
    params_file_text,
    simulator_settings,
    trajectory_settings,
)
from fracpd_ros.paper import reference


def controller(**changes: ParameterValue) -> dict[str, ParameterValue]:
    return defaults(CONTROLLER_PARAMETERS) | changes


def test_the_defaults_are_the_paper_set_up() -> None:
    settings = controller_settings(defaults(CONTROLLER_PARAMETERS))
    assert settings.config.gains == reference.TABLE3_GAINS[Law.PDD_HALF]
    assert settings.config.sample_time_s == 0.006
    assert settings.config.memory == 6
    assert settings.config.friction_kf == 1.45e-3
    assert settings.config.effort_limit == 3.4
    assert (settings.mode, settings.command_type) == (
        Mode.REALTIME,
        CommandType.FLOAT64_MULTI_ARRAY,
    )
    assert settings.joints == ("rotor",)
    pd_mu = controller_settings(controller(law="pd_mu")).config.gains
    assert pd_mu == reference.TABLE3_GAINS[Law.PD_MU]


def test_each_law_takes_only_its_own_gains() -> None:
    # kd, khd, kfd, mu all set: each law uses its own and ignores the rest.
    values = controller(kd=0.04, khd=0.2, kfd=0.3, mu=0.7)
    assert controller_settings(values | {"law": "pd"}).config.gains == Gains.pd(0.25, 0.04)
    assert controller_settings(values | {"law": "pd_mu"}).config.gains == Gains.pd_mu(
        0.25, 0.3, 0.7
    )
    pdd = controller_settings(values | {"law": "pdd_half"}).config.gains
    assert pdd == Gains.pdd_half(0.25, 0.04, 0.2)


def test_the_dimensionless_form_gives_table_3_eqs_11_to_13() -> None:
    for law, tuning in reference.TRAJECTORY_TUNINGS.items():
        values = controller(
            law=law,
            gain_form="dimensionless",
            zeta=tuning.zeta,
            psi=tuning.psi,
            phi=tuning.phi,
            mu=tuning.mu,
            inertia=reference.TUNING_INERTIA_KGM2,
        )
        gains = controller_settings(values).config.gains
        printed = reference.TABLE3_GAINS[law]
        assert gains.law is printed.law
        for name in ("kp", *law.info.gains):
            assert_allclose(getattr(gains, name), getattr(printed, name), rtol=5e-3)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"kp": 0.0}, r"kp=0.0: must be in \(0, inf\)"),
        ({"law": "pid"}, "law='pid': must be one of pd, pd_mu, pdd_half"),
        ({"law": "pd_mu", "mu": 2.5}, r"mu=2.5: must be in \[0, 2\]"),
        ({"memory": 0}, "memory=0: must be an integer >= 1"),
        ({"memory": 2.5}, "memory=2.5: must be an integer"),
        ({"effort_limit": 0.0}, "effort_limit=0.0"),
        ({"state_timeout": -1.0}, "state_timeout=-1.0"),
        ({"mode": "fast"}, "mode='fast': must be one of realtime, lockstep"),
        ({"command_type": "twist"}, "command_type='twist'"),
        ({"derivative_source": "guess"}, "derivative_source='guess'"),
        ({"joints": ("a", "a")}, "joints=.*distinct"),
        ({"joints": ()}, "joints=.*one or more"),
        ({"gain_form": "dimensionless", "inertia": 0.0}, "inertia=0.0"),
        ({"retune_transfer_samples": -2}, "retune_transfer_samples=-2"),
        ({"kd": float("nan")}, "kd=nan"),
    ],
)
def test_an_invalid_controller_set_names_the_parameter(
    changes: dict[str, ParameterValue], match: str
) -> None:
    with pytest.raises(CoreError, match=match):
        controller_settings(controller(**changes))


def test_a_missing_parameter_is_named() -> None:
    values = defaults(CONTROLLER_PARAMETERS)
    del values["kp"]
    with pytest.raises(CoreError, match="kp: parameter missing"):
        controller_settings(values)


def test_simulator_settings() -> None:
    settings = simulator_settings(defaults(SIMULATOR_PARAMETERS))
    assert (settings.model.rotor.inertia_kgm2, settings.model.rotor.viscous_friction) == (
        1.04e-3,
        1.45e-3,
    )
    assert settings.model.torque_limit_nm == 3.4
    assert settings.state_period_s == pytest.approx(0.001)
    with pytest.raises(CoreError, match=r"inertia=0\.0"):
        simulator_settings(defaults(SIMULATOR_PARAMETERS) | {"inertia": 0.0})
    with pytest.raises(CoreError, match=r"coulomb_friction=-1\.0"):
        simulator_settings(defaults(SIMULATOR_PARAMETERS) | {"coulomb_friction": -1.0})


def test_trajectory_settings() -> None:
    settings = trajectory_settings(defaults(TRAJECTORY_PARAMETERS))
    assert settings.setpoint == TrapezoidalProfile(0.2, 1.0, 80.0)
    step = trajectory_settings(
        defaults(TRAJECTORY_PARAMETERS) | {"profile": "step", "theta_r": 2.0}
    )
    assert step.setpoint == StepSetPoint(2.0, 0.0, 0.0)
    with pytest.raises(CoreError, match=r"alpha=0.5: must be in \(0, 0.5\)"):
        trajectory_settings(defaults(TRAJECTORY_PARAMETERS) | {"alpha": 0.5})
    with pytest.raises(CoreError, match=r"t_fin=0\.0"):
        trajectory_settings(defaults(TRAJECTORY_PARAMETERS) | {"t_fin": 0.0})


def test_every_spec_default_is_in_its_range() -> None:
    for specs in (CONTROLLER_PARAMETERS, SIMULATOR_PARAMETERS, TRAJECTORY_PARAMETERS):
        for spec in specs:
            assert spec.description
            if spec.low is not None and spec.high is not None:
                assert isinstance(spec.default, int | float)
                assert spec.low <= spec.default <= spec.high, spec.name


def test_law_names_are_the_core_laws() -> None:
    assert set(reference.LAWS) == set(Law)


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (1e-05, "1.0e-05"),
        (1e20, "1.0e+20"),
        (0.25, "0.25"),
        (3.236e-2, "0.03236"),
        (6, "6"),
        (True, "true"),
        ("pd", "pd"),
        ("true", "'true'"),
        ("1.5", "'1.5'"),
    ],
)
def test_values_are_written_as_the_yaml_rcl_reads(value: ParameterValue, text: str) -> None:
    # A float always carries a dot (1.0e-05), so rcl loads it as a double; a string that
    # reads as another type is quoted. The params-file and -p use the same writer.
    assert override_argument("x", value) == f"x:={text}"
    assert params_file_text("node", {"x": value}) == f"node:\n  ros__parameters:\n    x: {text}\n"


def test_trajectory_waits_for_the_configured_number_of_subscribers() -> None:
    assert trajectory_settings(defaults(TRAJECTORY_PARAMETERS)).min_subscribers == 1
    two = trajectory_settings({**defaults(TRAJECTORY_PARAMETERS), "min_subscribers": 2})
    assert two.min_subscribers == 2
    with pytest.raises(CoreError, match=r"min_subscribers=0: must be an integer >= 1"):
        trajectory_settings({**defaults(TRAJECTORY_PARAMETERS), "min_subscribers": 0})


def test_string_arrays_are_yaml_lists() -> None:
    assert override_argument("joints", ("a", "b")) == "joints:=[a, b]"
    text = params_file_text("node", {"joints": ("a", "b")})
    assert text == "node:\n  ros__parameters:\n    joints:\n    - a\n    - b\n"


def test_a_long_value_stays_on_one_line() -> None:
    # PyYAML folds flow sequences at 80 columns; a -p argument must not be folded.
    topics = tuple(f"/a/rather/long/topic/name/number_{k}" for k in range(6))
    argument = override_argument("topics", topics)
    assert "\n" not in argument
    assert argument == f"topics:=[{', '.join(topics)}]"
