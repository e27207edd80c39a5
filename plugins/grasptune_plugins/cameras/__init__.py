"""Depth cameras: ``realsense`` (Intel RealSense D400 series through pyrealsense2)."""
