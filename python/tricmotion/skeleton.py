"""The HumanML3D "t2m" 22-joint skeleton: names, parents, chains, left/right pairs.

Y up, metres, 20 fps. Everything that needs the skeleton imports it from here; the names and parents
are skeleton.json, which the page reads too.
"""
import json
from pathlib import Path

import numpy as np

SKELETON_FILE = Path(__file__).with_name("skeleton.json")      # the names and parents, shared with the page
_FILE = json.loads(SKELETON_FILE.read_text())
JOINT_NAMES: tuple[str, ...] = tuple(_FILE["joint_names"])
NUM_JOINTS = len(JOINT_NAMES)        # 22
FPS = 20

# HumanML3D's t2m_kinematic_chain: right leg, left leg, spine, right arm, left arm.
KINEMATIC_CHAIN = (
    (0, 2, 5, 8, 11),
    (0, 1, 4, 7, 10),
    (0, 3, 6, 9, 12, 15),
    (9, 14, 17, 19, 21),
    (9, 13, 16, 18, 20),
)

PARENTS = np.array(_FILE["parents"], dtype=np.int64)     # tests/python/test_skeleton.py: the chain's
PARENTS.setflags(write=False)

# HumanML3D's t2m_raw_offsets: unit direction of each bone in the rest pose.
RAW_OFFSETS = np.array([
    [0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, -1, 0], [0, 1, 0], [0, -1, 0],
    [0, -1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1], [0, 1, 0], [1, 0, 0], [-1, 0, 0], [0, 0, 1],
    [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0],
], dtype=np.float64)
RAW_OFFSETS.setflags(write=False)

LEFT_JOINTS = tuple(i for i, n in enumerate(JOINT_NAMES) if n.startswith("l_"))
RIGHT_JOINTS = tuple(JOINT_NAMES.index("r_" + JOINT_NAMES[i][2:]) for i in LEFT_JOINTS)

# Permutation that swaps every left joint with its right twin (used for mirroring).
MIRROR_PERM = np.arange(NUM_JOINTS)
MIRROR_PERM[list(LEFT_JOINTS)] = RIGHT_JOINTS
MIRROR_PERM[list(RIGHT_JOINTS)] = LEFT_JOINTS
MIRROR_PERM.setflags(write=False)

# Joint indices HumanML3D's feature code uses.
FOOT_LEFT = (7, 10)    # l_ankle, l_foot
FOOT_RIGHT = (8, 11)   # r_ankle, r_foot
FACE_JOINTS = (2, 1, 17, 16)  # r_hip, l_hip, r_shoulder, l_shoulder: sets the facing direction
