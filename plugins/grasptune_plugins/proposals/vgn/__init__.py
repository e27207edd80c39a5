"""VGN (Volumetric Grasping Network) proposal adapter: TSDF fusion, network, post-processing.

torch and open3d are imported only when a grid is fused or the network runs.
"""

from .adapter import VGNAdapter, register

__all__ = ["VGNAdapter", "register"]
