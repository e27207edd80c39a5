"""The closure schedule: strong unilateral loading pauses, bilateral readiness fires, the limit fires."""

from grasptune_sdk.closure import ClosureConfig, ClosureSchedule
from tests.core.test_contact import pair


def test_no_contact_closes_fast_and_allows_forward():
    d = ClosureSchedule().update(pair(0, 0), 0)
    assert d.close_increment_m == ClosureConfig().free_close_m and d.forward_scale == 1.0
    assert not d.final_close and d.close_cue == 1.0


def test_unilateral_freezes_forward_keeps_closing():
    d = ClosureSchedule().update(pair(50, 0), 0)
    assert d.freeze and not d.strong_unilateral and d.forward_scale == 0.0
    assert 0 < d.close_increment_m < ClosureConfig().free_close_m


def test_strong_unilateral_pauses_closure_and_forward():
    d = ClosureSchedule().update(pair(500, 0), 0)
    assert d.strong_unilateral and d.close_increment_m == 0.0 and d.forward_scale == 0.0


def test_strict_readiness_triggers_final_closure_on_second_frame():
    s = ClosureSchedule()
    assert not s.update(pair(100, 100), 0).final_close
    d = s.update(pair(110, 100), 1)
    assert d.final_close and d.trigger == "strict"


def test_limit_triggers_final_closure():
    s = ClosureSchedule(ClosureConfig(max_refine_steps=5))
    assert not s.update(pair(0, 0), 4).final_close
    d = s.update(pair(0, 0), 5)
    assert d.final_close and d.trigger == "limit"
