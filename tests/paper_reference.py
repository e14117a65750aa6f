"""Reference numbers of the paper's case, checked against the paper and recomputed independently
(docs/model.md says where the printed paper differs): the test oracle."""

import numpy as np

PAPER_POSE = np.array([0.5, 1.0, 1.5, -0.3489, 0.9071, 0.1279])
PAPER_LENGTHS = np.array([2.3523, 3.4806, 2.9890, 1.6611])
#: the notes' lengths of the paper's pose under R = Rx Ry Rz
PAPER_LENGTHS_5_DIGITS = np.array([2.35233, 3.48056, 2.98892, 1.66110])
#: the exact equilibrium for the paper's rounded lengths (7 digits as printed in the notes)
EXACT_EQUILIBRIUM = np.array(
    [0.4977242, 1.0006160, 1.4999808, -0.3499347, 0.8952624, 0.1265094, 1.3381115, 0.3620790, 0.5980835, 2.0263466]
)
#: the paper's two GA answers and their Delta (notes: 7.4e-5 and 2.2e-5)
PAPER_GA_ANSWERS = (
    (np.array([0.4929, 1.0046, 1.5033, -0.3584, 0.8916, 0.1363, 1.3476, 0.3606, 0.5894, 2.0322]), 7.4e-5),
    (np.array([0.4963, 1.0006, 1.5010, -0.3532, 0.8935, 0.1300, 1.3353, 0.3697, 0.5891, 2.0347]), 2.2e-5),
)
PAPER_STABILITY_EIGENVALUE = 0.28
