"""Motion capture in: the BVH reader, vectorised forward kinematics, rig maps and the
paper's body model (18 labels in the body-centred frame). Metres, z-up."""
