"""World presets and composed world names (no MuJoCo needed)."""

import pytest

from grasptune_sdk.bench.config import EvalConfig
from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.world_config import CHANGES, IDEAL, REALISTIC, WORLDS, WorldConfig, world_config


def test_presets_and_default():
    assert world_config() is REALISTIC and world_config("ideal") is IDEAL
    assert set(WORLDS) == {"realistic", "ideal", "hard"}
    assert REALISTIC.proposal_views == 1 and IDEAL.proposal_views == 6
    assert REALISTIC.gripper.spec.max_opening_m == pytest.approx(0.085) and REALISTIC.gripper.coupled
    assert IDEAL.gripper.spec.max_opening_m == pytest.approx(0.116) and not IDEAL.gripper.coupled


def test_every_change_moves_only_its_fields_and_all_changes_make_the_realistic_world():
    everything = "ideal" + "".join(f"+{c}" for c in CHANGES)
    assert world_config(everything).to_json() | {"name": "realistic"} == REALISTIC.to_json()
    for change, fields in CHANGES.items():
        w = world_config(f"ideal+{change}")
        for f in WorldConfig.__dataclass_fields__:
            if f == "name":
                continue
            expected = REALISTIC if f in fields else IDEAL
            assert getattr(w, f) == getattr(expected, f), (change, f)
    back = world_config("realistic-tactile-wrist")
    assert back.tactile is None and back.wrist_depth_noise is None and back.proposal_views == 1


@pytest.mark.parametrize("bad", ["bogus", "ideal+nothing", "", "+friction"])
def test_unknown_world_names_are_refused_naming_the_field(bad):
    with pytest.raises(InvalidInputError, match="world"):
        world_config(bad)
    with pytest.raises(InvalidInputError, match="world"):
        EvalConfig(classes=("apple",), world=bad)


def test_eval_config_round_trip_and_old_runs_are_ideal():
    cfg = EvalConfig(classes=("apple",), world="ideal+friction", views=3, oracle_error="centred")
    assert EvalConfig.from_json(cfg.to_json()) == cfg
    old = cfg.to_json()
    for k in ("world", "views", "oracle_error"):
        old.pop(k)
    assert EvalConfig.from_json(old).world == "ideal"
    with pytest.raises(InvalidInputError, match="oracle_error"):
        EvalConfig(classes=("apple",), oracle_error="perfect")
    with pytest.raises(InvalidInputError, match="views"):
        EvalConfig(classes=("apple",), views=0)


def test_grip_force_range_must_fit_the_gripper():
    from dataclasses import replace

    with pytest.raises(InvalidInputError, match="grip_force_range_n"):
        replace(REALISTIC, grip_force_range_n=(5.0, 15.0))  # below the 2F-85's 20 N minimum


def test_the_hard_world_is_the_realistic_one_at_the_upper_end():
    """Only pose errors, friction and the sensor differ; each in the harder direction."""
    from dataclasses import fields

    hard = world_config("hard")
    differ = {f.name for f in fields(WorldConfig) if getattr(hard, f.name) != getattr(REALISTIC, f.name)}
    assert differ == {"name", "pad_friction_range", "table_friction_range", "tactile", "oracle_error"}
    assert hard.pad_friction_range[1] < REALISTIC.pad_friction_range[1]
    assert hard.tactile.noise_sd_m > REALISTIC.tactile.noise_sd_m
    assert hard.tactile.latency_ticks > REALISTIC.tactile.latency_ticks
    assert world_config("hard-tactile").tactile is None  # changes compose on it as on the others


def test_hard_oracle_errors_fall_in_their_ranges():
    import math

    from grasptune_sdk.sim.oracle_error import draw_oracle_error

    err = world_config("hard").oracle_error
    for seed in range(200):
        d = draw_oracle_error(err, seed)
        assert 0.020 <= math.hypot(*d.lateral_m) <= 0.030
        assert 10.0 <= abs(math.degrees(d.yaw_rad)) <= 15.0 and 5.0 <= abs(math.degrees(d.tilt_rad)) <= 10.0
        assert 0.006 <= abs(d.depth_m) <= 0.012
