import numpy as np
import pytest

from skelrepro.eval.kinematics import CMU_SKELETON, H36M_SKELETON, forward_kinematics


@pytest.mark.parametrize("skeleton", [H36M_SKELETON, CMU_SKELETON])
def test_bone_lengths_are_preserved(skeleton):
    rng = np.random.RandomState(1)
    frames = rng.normal(0, 0.8, (5, 3 + 3 * skeleton.n_joints))
    pos = forward_kinematics(frames, skeleton)
    assert pos.shape == (5, skeleton.n_joints, 3)
    for j, p in enumerate(skeleton.parents):
        if p >= 0:
            lengths = np.linalg.norm(pos[:, j] - pos[:, p], axis=-1)
            # rtol: Rodrigues divides by theta + float32 eps (as the reference), ~1e-7 off orthonormal
            np.testing.assert_allclose(lengths, np.linalg.norm(skeleton.offsets[j]), rtol=1e-6)


def test_rest_pose_is_the_sum_of_offsets():
    pos = forward_kinematics(np.zeros(99), H36M_SKELETON)
    # right foot = root + hip + knee + ankle offsets
    expected = H36M_SKELETON.offsets[[0, 1, 2, 3]].sum(axis=0)
    np.testing.assert_allclose(pos[3], expected)
    assert pos[3][1] < -800 and pos[13][1] > 400  # feet below, head above the hips


def test_translation_and_shape_check():
    frames = np.zeros(99)
    frames[:3] = [10, 20, 30]
    np.testing.assert_allclose(forward_kinematics(frames, H36M_SKELETON, translate=True)[0], [10, 20, 30])
    with pytest.raises(ValueError, match="expected 99 columns"):
        forward_kinematics(np.zeros(117), H36M_SKELETON)
