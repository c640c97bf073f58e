"""Hand kinematics: conventions, batches, and the 18-number configuration."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from zoo.geometry import OccupancyOracle, make_shape
from zoo.systems.shape_from_grasp.grasp_simulation import simulate_grasps
from zoo.systems.shape_from_grasp.hand import HAND_CONFIG_DIM, HandModel, config_from_pose


def test_straight_fingers_at_the_identity_pose() -> None:
    hand = HandModel()
    pose = hand.forward_kinematics(np.zeros(HAND_CONFIG_DIM))
    np.testing.assert_allclose(pose.base_pose, np.eye(4))
    l0, l1, l2 = hand.link_lengths
    for f, base in enumerate(hand.finger_bases):
        heights = [0.0, l0, l0 + l1, l0 + l1 + l2]  # straight fingers point along +z
        expected = np.array(base) + np.outer(heights, [0.0, 0.0, 1.0])
        np.testing.assert_allclose(pose.joints[f], expected, atol=1e-12)
        np.testing.assert_allclose(pose.fingertip_rot[f][:, 2], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(pose.fingertip_pos, pose.joints[:, 3])


def test_flexion_bends_fingers_towards_the_palm_centre_line() -> None:
    hand = HandModel()
    config = np.zeros(HAND_CONFIG_DIM)
    config[6:] = np.tile([np.pi / 2, 0.0, 0.0], 4)  # joint 0 at 90 degrees, rest straight
    pose = hand.forward_kinematics(config)
    reach = sum(hand.link_lengths)
    for f in range(3):  # fingers on +y bend to -y
        np.testing.assert_allclose(
            pose.fingertip_pos[f], np.array(hand.finger_bases[f]) - [0, reach, 0], atol=1e-12
        )
        np.testing.assert_allclose(pose.fingertip_rot[f][:, 0], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(  # the thumb on -y bends to +y
        pose.fingertip_pos[3], np.array(hand.finger_bases[3]) + [0, reach, 0], atol=1e-12
    )


def test_joint_angles_accumulate_along_the_finger() -> None:
    hand = HandModel()
    config = np.zeros(HAND_CONFIG_DIM)
    config[6 + 3 * 1 : 6 + 3 * 2] = [0.3, 0.4, 0.5]  # finger 1 only
    pose = hand.forward_kinematics(config)
    l0, l1, l2 = hand.link_lengths
    phis = np.cumsum([0.3, 0.4, 0.5])
    # finger 1 bends in the hand's y-z plane, towards -y
    steps = np.array([[0.0, -np.sin(p), np.cos(p)] for p in phis]) * np.array([[l0], [l1], [l2]])
    expected = np.array(hand.finger_bases[1]) + np.concatenate([[[0, 0, 0]], np.cumsum(steps, 0)])
    np.testing.assert_allclose(pose.joints[1], expected, atol=1e-12)
    straight = np.array(hand.finger_bases[0]) + [0, 0, l0 + l1 + l2]  # other fingers unmoved
    np.testing.assert_allclose(pose.joints[0, 3], straight)


def test_base_pose_moves_everything_rigidly() -> None:
    hand = HandModel()
    rng = np.random.default_rng(0)
    config = rng.normal(size=HAND_CONFIG_DIM)
    local = config.copy()
    local[:6] = 0.0
    pose, ref = hand.forward_kinematics(config), hand.forward_kinematics(local)
    rot = Rotation.from_rotvec(config[3:6]).as_matrix()
    np.testing.assert_allclose(pose.base_pose[:3, :3], rot, atol=1e-12)
    np.testing.assert_allclose(pose.base_pose[:3, 3], config[:3])
    np.testing.assert_allclose(pose.joints, ref.joints @ rot.T + config[:3], atol=1e-12)
    np.testing.assert_allclose(pose.fingertip_rot, rot @ ref.fingertip_rot, atol=1e-12)


def test_batches_keep_their_shape() -> None:
    hand = HandModel()
    configs = np.random.default_rng(1).normal(size=(2, 5, HAND_CONFIG_DIM))
    pose = hand.forward_kinematics(configs)
    assert pose.base_pose.shape == (2, 5, 4, 4)
    assert pose.joints.shape == (2, 5, 4, 4, 3)
    assert pose.fingertip_pos.shape == (2, 5, 4, 3)
    assert pose.fingertip_rot.shape == (2, 5, 4, 3, 3)
    one = hand.forward_kinematics(configs[1, 3])
    np.testing.assert_allclose(pose.joints[1, 3], one.joints)
    with pytest.raises(ValueError, match="18 numbers"):
        hand.forward_kinematics(np.zeros((3, 17)))


def test_config_from_pose_round_trips() -> None:
    config = np.random.default_rng(2).normal(size=HAND_CONFIG_DIM)
    config[3:6] *= 0.5  # a rotation vector of angle < pi is unique
    pose = HandModel().forward_kinematics(config)
    np.testing.assert_allclose(config_from_pose(pose.base_pose, config[6:]), config, atol=1e-12)


def test_forward_kinematics_reproduces_a_simulated_grasp() -> None:
    rng = np.random.default_rng(3)
    hand = HandModel()
    mesh = make_shape("revolution", rng)
    grasps = simulate_grasps(mesh, OccupancyOracle(mesh), rng, 2, hand=hand)
    assert grasps
    for grasp in grasps:
        assert grasp.hand_config.shape == (HAND_CONFIG_DIM,)
        pose = hand.forward_kinematics(grasp.hand_config)
        np.testing.assert_allclose(pose.fingertip_pos, grasp.fingertip_pos, atol=1e-5)
        np.testing.assert_allclose(pose.fingertip_rot, grasp.fingertip_rot, atol=1e-5)
        np.testing.assert_allclose(pose.base_pose, grasp.base_pose, atol=1e-5)
