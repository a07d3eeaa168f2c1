"""The scene of a run (usv_sim/core/scene.py): hand-checked geometry."""
import numpy as np

from usv_sim.core.scene import DISTURBANCE_M_PER_N, TRAIL_EVERY_S, Scene


def test_hull_slot_arrow_and_trail_by_hand():
    dt = 0.01
    scene = Scene(["leader", "f1"], [(0.0, 0.0), (-2.0, 1.0)], dt, length=1.0, beam=0.4)
    every = round(TRAIL_EVERY_S / dt)
    x = np.array([[10.0, 5.0, np.pi / 2, 1.0, 0.0, 0.0], [8.0, 3.0, 0.0, 1.0, 0.0, 0.0]])
    d = np.array([[2.0, 0.0, 0.1], [0.0, -4.0, 0.0]])
    desired = np.array([[10.0, 6.0], [9.0, 3.0]])
    for k in range(2 * every + 1):
        items = {(v, kind): pts for v, kind, pts in scene.add(k, x + [0.01 * k, 0, 0, 0, 0, 0], desired, d)}
    moved = x + [0.01 * 2 * every, 0, 0, 0, 0, 0]
    # the leader points north: its bow half a length north of it, its hull closed
    np.testing.assert_allclose(items[("leader", "hull")][0], moved[0, :2] + [0.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(items[("leader", "hull")][0], items[("leader", "hull")][-1])
    # f1's slot, eq. (6): L = (-2, 1) turned by the leader's heading (90 deg) -> (-1, -2) from it
    np.testing.assert_allclose(items[("f1", "slot")][0], moved[0, :2] + [-1.0, -2.0], atol=1e-12)
    assert ("leader", "slot") not in items
    # the disturbance arrow in the world frame: the leader's 2 N surge force points north
    np.testing.assert_allclose(items[("leader", "force")][1] - items[("leader", "force")][0],
                               [0.0, 2.0 * DISTURBANCE_M_PER_N], atol=1e-12)
    np.testing.assert_allclose(items[("f1", "force")][1] - items[("f1", "force")][0], [0.0, -4.0 * DISTURBANCE_M_PER_N])
    # the trail: the positions of steps 0, every, 2 every; the leader's path: its desired points
    np.testing.assert_allclose(items[("f1", "trail")][:, 0], 8.0 + 0.01 * np.array([0, every, 2 * every]))
    assert items[("leader", "path")].shape == (3, 2)
    np.testing.assert_allclose(items[("f1", "desired")], [[9.0, 3.0]])


def test_the_trail_keeps_its_period_whatever_the_scene_period():
    """Shown every 7 steps (scene_every_steps 7): a trail point at the first shown step of
    each TRAIL_EVERY_S (0, 105, 203 for a 1 s period at 100 Hz)."""
    dt = 0.01
    scene = Scene(["leader"], [(0.0, 0.0)], dt, length=1.0, beam=0.4)
    for k in range(0, 210, 7):
        x = np.array([[float(k), 0.0, 0.0, 0.0, 0.0, 0.0]])
        items = {kind: pts for _, kind, pts in scene.add(k, x, x[:, :2], np.zeros((1, 3)))}
    assert round(TRAIL_EVERY_S / dt) == 100
    np.testing.assert_allclose(items["trail"][:, 0], [0.0, 105.0, 203.0])
