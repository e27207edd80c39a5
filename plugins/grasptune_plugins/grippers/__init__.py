"""Parallel-jaw grippers: ``robotiq`` (2F-85 over the URCap socket) and ``jodell`` (Modbus-RTU)."""
