import numpy as np

from tricmotion import skeleton as sk


def test_parents_form_a_tree_rooted_at_pelvis():
    assert sk.PARENTS[0] == -1
    assert (sk.PARENTS[1:] >= 0).all()
    # every parent comes before its child, so one forward pass does forward kinematics
    assert all(sk.PARENTS[j] < j for j in range(1, sk.NUM_JOINTS))
    assert sk.JOINT_NAMES[sk.PARENTS[sk.JOINT_NAMES.index("l_collar")]] == "spine3"


def test_parents_are_the_kinematic_chains():
    """skeleton.json's parents (which the page and the clip JSON use) are HumanML3D's t2m chains."""
    from_chains = np.full(sk.NUM_JOINTS, -1)
    for chain in sk.KINEMATIC_CHAIN:
        for parent, child in zip(chain[:-1], chain[1:]):
            from_chains[child] = parent
    assert sk.PARENTS.tolist() == from_chains.tolist()
    assert sk.NUM_JOINTS == len(sk.PARENTS) == 22


def test_mirror_permutation_swaps_left_and_right():
    perm = sk.MIRROR_PERM
    assert (perm[perm] == np.arange(sk.NUM_JOINTS)).all()
    for j, name in enumerate(sk.JOINT_NAMES):
        other = sk.JOINT_NAMES[perm[j]]
        if name.startswith("l_"):
            assert other == "r_" + name[2:]
        elif not name.startswith("r_"):
            assert other == name
