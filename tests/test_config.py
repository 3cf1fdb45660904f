"""Typed config: integer sample ratio, type checks, validation messages."""

from __future__ import annotations

import dataclasses
import math

import pytest

from skillsim.cohort import CohortConfig
from skillsim.config import ConfigError, build, replace
from skillsim.device import DeviceConfig, SimConfig
from skillsim.policy import GuidanceConfig
from skillsim.scenario import PATH_KINDS, Timing
from skillsim.skillnet.model import SkillNetConfig
from skillsim.trainee import HandProfile
from skillsim.transfer import PaperTransferConfig, SkillTransferConfig


def test_default_time_base_is_33_physics_steps_per_sample():
    sim = SimConfig()
    assert sim.steps_per_sample == 33
    assert 1 / sim.sim_dt == pytest.approx(990.0)


def test_sample_period_must_be_an_integer_number_of_physics_steps():
    with pytest.raises(ConfigError, match="sample_dt"):
        SimConfig(sim_dt=0.001)  # 1/30 s is not a multiple of 1 ms
    assert SimConfig(sim_dt=1 / 1200).steps_per_sample == 40


@pytest.mark.parametrize(
    "data, message",
    [
        ({"tremor_amp_m": "big"}, "expected a number"),
        ({"tremor_amp_m": True}, "expected a number"),
        ({"tremor": 1.0}, "unknown key 'tremor'"),
        ({"delay_s": 2.0}, "delay_s"),
        ({"tremor_amp_m": float("nan")}, "finite"),
    ],
)
def test_build_rejects_bad_tables(data, message):
    with pytest.raises(ConfigError, match=message) as err:
        build(HandProfile, data, "file.toml: hand")
    assert str(err.value).startswith("file.toml: hand")


def test_replace_validates_like_build():
    assert replace(HandProfile(), "hand", tremor_amp_m=2e-4).tremor_amp_m == 2e-4
    with pytest.raises(ConfigError, match="tremor_amp_m"):
        replace(HandProfile(), "hand", tremor_amp_m=1.0)


def test_integers_are_accepted_where_numbers_are_expected():
    assert build(HandProfile, {"stiffness_n_m": 150}, "x").stiffness_n_m == 150.0


BOUNDED = [
    (cls, f)
    for cls in (
        SimConfig,
        DeviceConfig,
        HandProfile,
        PaperTransferConfig,
        SkillTransferConfig,
        GuidanceConfig,
        *PATH_KINDS.values(),
        Timing,
        CohortConfig,
        SkillNetConfig,
    )
    for f in dataclasses.fields(cls)
    if "bounds" in f.metadata
]


@pytest.mark.parametrize(
    ("cls", "field"), BOUNDED, ids=[f"{cls.__name__}.{f.name}" for cls, f in BOUNDED]
)
def test_every_declared_range_is_checked_with_the_field_and_its_unit(cls, field):
    low, high, above = field.metadata["bounds"]
    default = getattr(cls(), field.name)
    outside = (low - 1.0) if not above else low  # just outside the lower end
    value = tuple(outside for _ in default) if isinstance(default, tuple) else outside
    if isinstance(default, int) and not isinstance(default, bool):
        value = int(low) - 1 if not above else int(low)
    with pytest.raises(ConfigError, match=rf"^{field.name}: expected .*{field.metadata['unit']}"):
        dataclasses.replace(cls(), **{field.name: value})
    if math.isfinite(high):
        too_big = (
            tuple(high * 2 + 1 for _ in default) if isinstance(default, tuple) else high * 2 + 1
        )
        with pytest.raises(ConfigError, match=rf"^{field.name}: "):
            dataclasses.replace(cls(), **{field.name: too_big})
    if field.metadata["below"]:  # an excluded upper end is itself outside
        end = tuple(high for _ in default) if isinstance(default, tuple) else high
        with pytest.raises(ConfigError, match=rf"^{field.name}: expected .*less than"):
            dataclasses.replace(cls(), **{field.name: end})
