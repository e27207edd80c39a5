"""The second built-in simulated tactile backend: white noise and a dead-taxel mask on the world's maps,
selected by name through the one factory (``--tactile sim-noisy``)."""

import numpy as np
import pytest

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.geometry import translation
from grasptune_sdk.plugins import build_registry
from grasptune_sdk.sim import EpisodeSpec

REGISTRY = build_registry()


def _pressed(world):
    """A scene with both fingers closed on the object (contact on both pads)."""
    world.reset(EpisodeSpec("lemon", seed=4))
    p = world.oracle_proposal()
    world.arm.move_free(p.pose)
    world.arm.command_fingers(0.0, 10.0)
    for _ in range(60):
        world.arm.sync()


def test_dead_taxels_read_zero_and_the_rest_are_noisy(small_world):
    noisy = REGISTRY.make("tactile", "sim-noisy", {"noise_std_m": 5e-5, "dead_fraction": 0.2}, world=small_world)
    _pressed(small_world)
    exact = small_world.tactile.peek()
    frame = noisy.read()
    dead = noisy.dead_mask(0)
    assert 0.15 < dead.mean() < 0.25  # about dead_fraction of the taxels
    assert np.all(frame.left_m[dead] == 0.0) and np.any(exact.left_m[dead] > 1e-4)  # contact hidden by the mask
    alive = ~dead & (exact.left_m > 1e-4)
    err = frame.left_m[alive] - exact.left_m[alive]
    assert 3e-5 < err.std() < 7e-5 and abs(err.mean()) < 1e-5
    assert frame.left_m.dtype == np.float32 and frame.left_m.min() >= 0.0


def test_the_mask_is_the_episodes_own(small_world):
    a = REGISTRY.make("tactile", "sim-noisy", world=small_world)
    b = REGISTRY.make("tactile", "sim-noisy", world=small_world)
    small_world.reset(EpisodeSpec("apple", seed=1))
    mask = a.dead_mask(1).copy()
    assert np.array_equal(mask, b.dead_mask(1)) and mask.any()  # every controller of a trial sees the same mask
    small_world.reset(EpisodeSpec("apple", seed=2))
    assert not np.array_equal(mask, a.dead_mask(1))


@pytest.mark.parametrize("options, field", [({"dead_fraction": 0.9}, "dead_fraction"),
                                            ({"noise_std_m": -1.0}, "noise_std_m"),
                                            ({"noise_mm": 1.0}, "noise_mm")])
def test_bad_options_name_the_field(small_world, options, field):
    with pytest.raises(InvalidInputError, match=field):
        REGISTRY.make("tactile", "sim-noisy", options, world=small_world)


def test_the_default_backend_through_the_factory_reads_what_the_world_reads(small_world):
    made = REGISTRY.make("tactile", "sim-indentation", world=small_world)
    _pressed(small_world)
    small_world.arm.servo_tcp(small_world.arm.state().tcp_pose_base @ translation(0, 0, 0))
    np.testing.assert_array_equal(made.read().left_m, small_world.tactile.read().left_m)
