import numpy as np

from grasptune_sdk import geometry as g


def test_residual_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.normal(size=3)
        T = g.make_pose(g.matrix_from_rotvec(q), rng.normal(size=3))
        r = np.array([0.01, -0.005, 0.003, 0.05])
        np.testing.assert_allclose(g.residual_of(T, g.apply_residual(T, r)), r, atol=1e-12)


def test_native_tcp_round_trip_and_ur():
    T = g.make_pose(g.rot_x(0.4) @ g.rot_z(1.0), [0.3, -0.2, 0.5])
    C = g.rot_y(np.pi / 2)
    back = g.tcp_to_native(g.native_to_tcp(T, C, 0.03), C, 0.03)
    np.testing.assert_allclose(back, T, atol=1e-12)
    np.testing.assert_allclose(g.pose_from_ur(g.pose_to_ur(T)), T, atol=1e-12)


def test_pose_from_axes_is_canonical():
    T = g.pose_from_axes([0, 0, -1], [0, 1, 0.2], [0.1, 0.2, 0.3])
    assert g.is_rotation(T[:3, :3])
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1])
    assert abs(T[:3, 1] @ T[:3, 2]) < 1e-12
