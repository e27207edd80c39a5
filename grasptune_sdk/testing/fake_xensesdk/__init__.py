"""A stand-in for ``xensesdk`` 2.0.1 (the only release with a CPython 3.11 wheel), for tests without a sensor.

It mirrors the public API listed in shared/specs/hardware.md section 1.3: ``Sensor.create`` /
``createSolver`` / ``scanSerialNumber``, the ``Sensor.OutputType`` values, ``selectSensorInfo``,
``calibrateSensor``, ``release`` and the rest, with the documented shapes (Difference / Rectify
(700, 400, 3) uint8, Depth (700, 400) float32 mm, Force (35, 20, 3), TimeStamp float seconds) and the
documented no-device errors. Devices live on a :class:`FakeXenseBus`, not in module globals::

    bus = FakeXenseBus()
    left = bus.attach("OG000018", cam_id=0)
    monkeypatch.setitem(sys.modules, "xensesdk", bus.module())
    left.press(row=350, col=200, radius_px=40, amplitude=60)   # a contact on the Difference image
    left.freeze()                                             # stale frames
"""

from .bus import FakeXenseBus, FakeXenseDevice
from .sensor import OutputType

__all__ = ["FakeXenseBus", "FakeXenseDevice", "OutputType"]
