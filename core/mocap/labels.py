"""The eighteen labelled points of the paper's human body model (Fig. 4a).

Every stage names the dancer's joints by these labels; a rig map (:mod:`dancebench.mocap.rigs`)
says which node of a motion-capture skeleton gives each.
"""

LABELS = (
    "HEAD", "CSH", "LSH", "RSH", "LELB", "RELB", "LHND", "RHND", "MSP",
    "CHIP", "LHIP", "RHIP", "LKNEE", "RKNEE", "LANK", "RANK", "LFOOT", "RFOOT",
)  # fmt: skip
