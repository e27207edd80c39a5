"""xense tactile backend against the fake xensesdk 2.0.1 module (no sensor on this machine)."""

from __future__ import annotations

import sys
import time

import numpy as np
import pytest

from grasptune_sdk.contact import features
from grasptune_sdk.errors import HardwareError, InvalidInputError, MissingDependencyError
from grasptune_sdk.protocols import TactileBackend
from grasptune_sdk.testing.fake_xensesdk import FakeXenseBus
from grasptune_plugins.tactile.xense import XenseTactile
from grasptune_plugins.tactile.xense_calibrate import XenseBaseline, capture_baseline


@pytest.fixture
def bus(monkeypatch):
    bus = FakeXenseBus()
    monkeypatch.setitem(sys.modules, "xensesdk", bus.module())
    return bus


@pytest.fixture
def pair(bus):
    left = bus.attach("OG000018", cam_id=0, fps=60.0)
    right = bus.attach("OG000019", cam_id=2, fps=60.0, phase_s=0.004)
    return left, right


def make(**kwargs):
    kwargs.setdefault("baseline", None)
    t = XenseTactile("OG000018", "OG000019", **kwargs)
    if t.baseline is None:
        t.set_baseline(capture_baseline(t, n_frames=8, period_s=0.02))
    return t


def test_fake_mirrors_the_documented_api(bus):
    Sensor = sys.modules["xensesdk"].Sensor
    for name in ("create", "createSolver", "scanSerialNumber", "selectSensorInfo", "calibrateSensor",
                 "registerCallback", "release", "getCameraID", "getInferModes", "getNetworkStatus",
                 "resetRectifySize", "exportRuntimeConfig", "drawMarker2D", "drawMarkerMove"):
        assert callable(getattr(Sensor, name)), name
    assert (Sensor.OutputType.Difference, Sensor.OutputType.TimeStamp, Sensor.OutputType.Raw) == (2, 17, 1000)
    assert Sensor.scanSerialNumber() == {}
    with pytest.raises(ValueError, match="at least one of cam_id"):
        Sensor.create(None)
    with pytest.raises(ValueError, match="Bad cam_id: 0"):
        Sensor.create(0)
    with pytest.raises(ValueError, match="Bad serial number: OG000123"):
        Sensor.create("OG000123")
    with pytest.raises(RuntimeError, match="Cannot open camera 0"):
        Sensor.create(0, check_serial=False)


def test_no_sensor_is_a_clear_message(bus):
    with pytest.raises(HardwareError, match="no Xense sensor found.*udev"):
        XenseTactile("OG000018", "OG000019")
    bus.attach("OG000018", cam_id=0)
    with pytest.raises(HardwareError, match="right sensor 'OG000019' could not be opened.*Bad serial number"):
        XenseTactile("OG000018", "OG000019")


def test_missing_sdk_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "xensesdk", None)
    with pytest.raises(MissingDependencyError, match=r"pip install 'grasptune\[xense\]'"):
        XenseTactile("OG000018", "OG000019")


def test_maps_follow_the_tcp_convention_and_scale(pair, capfd):
    left, right = pair
    with make() as t:
        assert isinstance(t, TactileBackend)
        assert capfd.readouterr().out == ""  # the SDK's device listing went to stderr
        frame = t.read()
        assert frame.left_m.shape == frame.right_m.shape == (200, 350) and frame.left_m.dtype == np.float32
        assert features(frame.left_m, frame.right_m, t.area_threshold_m).left.area_px == 0  # noise below threshold
        # a press near the fingertip end (image row 650 of 700) at the low-x side (image col 50 of 400)
        for device in (left, right):
            device.press(row=650, col=50, radius_px=15, amplitude=60)
        time.sleep(0.05)
        frame = t.read()
        peak_l = np.unravel_index(np.argmax(frame.left_m), frame.left_m.shape)
        peak_r = np.unravel_index(np.argmax(frame.right_m), frame.right_m.shape)
        assert abs(peak_l[0] - 25) <= 2 and abs(peak_l[1] - 325) <= 2  # rows = TCP x, cols = TCP z (tip last)
        assert abs(peak_r[0] - 174) <= 2 and abs(peak_r[1] - 325) <= 2  # the facing sensor sees x mirrored
        assert frame.left_m.max() == pytest.approx(60e-5, rel=0.1)  # 1e-5 m per Difference unit
        f = features(frame.left_m, frame.right_m, t.area_threshold_m)
        assert f.left.area_px > 100 and f.right.area_px > 100
        assert frame.seq == 2 and frame.timestamp_s > 0


def test_stale_frames_fault(pair):
    left, _ = pair
    with make(stale_after_s=0.1) as t:
        t.read()
        left.freeze()
        t0 = time.monotonic()
        with pytest.raises(HardwareError, match=r"xense left \(OG000018\): stale frames"):
            while time.monotonic() - t0 < 1.0:
                t.read()
                time.sleep(0.02)
        assert time.monotonic() - t0 < 0.1 + 0.1


@pytest.mark.parametrize("flag, message", [("nan", "non-finite"), ("unavailable", "returned None"),
                                           ("unplugged", "still plugged in")])
def test_bad_frames_fault(pair, flag, message):
    _, right = pair
    with make() as t:
        setattr(right, flag, True)
        with pytest.raises(HardwareError, match=f"xense right.*{message}"):
            t.read()


def test_unsynchronised_pair_fault(bus):
    bus.attach("OG000018", cam_id=0, fps=60.0)
    bus.attach("OG000019", cam_id=2, fps=2.0)  # one frame every 0.5 s: pairs drift apart
    zeros = np.zeros((700, 400, 3), np.float32)
    with make(baseline=XenseBaseline(zeros, zeros, 1e-5, 1e-5), stale_after_s=2.0, read_timeout_s=0.1,
              max_pair_skew_s=0.02) as t:
        with pytest.raises(HardwareError, match="no synchronised pair"):
            for _ in range(20):
                t.read()
                time.sleep(0.03)


def test_baseline_file_round_trip_and_serial_check(pair, tmp_path):
    with make() as t:
        path = t.baseline.save(tmp_path / "b.npz")
        loaded = XenseBaseline.load(path)
        assert loaded.left_threshold_m == t.baseline.left_threshold_m and loaded.n_frames == 8
        np.testing.assert_array_equal(loaded.right_image, t.baseline.right_image)
    with XenseTactile("OG000018", "OG000019", baseline=path) as t:
        assert t.area_thresholds_m == (loaded.left_threshold_m, loaded.right_threshold_m)
        assert t.read().left_m.shape == (200, 350)
    with XenseTactile("OG000019", "OG000018", baseline=None) as t:
        with pytest.raises(InvalidInputError, match="captured on OG000019"):
            t.set_baseline(loaded)


def test_calibrate_command_writes_a_baseline(pair, tmp_path):
    import typer
    from typer.testing import CliRunner

    from grasptune_plugins.tactile.xense_calibrate import add_xense_commands

    app = typer.Typer()
    add_xense_commands(app)
    out = tmp_path / "base.npz"
    result = CliRunner().invoke(app, ["xense", "calibrate", "--left", "OG000018", "--right", "OG000019",
                                      "--out", str(out), "--frames", "6", "--period-s", "0.02"])
    assert result.exit_code == 0, result.output
    assert XenseBaseline.load(out).n_frames == 6
    result = CliRunner().invoke(app, ["xense", "calibrate", "--left", "OG1", "--right", "OG2", "--out", str(out)])
    assert result.exit_code == 1 and "could not be opened" in result.output
