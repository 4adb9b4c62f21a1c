"""The stepping dance (beyond the paper): the robot shifts its weight and steps at the beat like
the dancer, balanced by the ZMP. NAO's numbers are its own; another robot's come from its
description and NAO's scaled by leg length (:mod:`.robot`).

The human's support on the meter (:mod:`dancebench.mocap.support`, per class in the TGA) becomes
a step plan for NAO (:mod:`.plan`: NAO's footstep range, touchdowns on the beat grid, single
support of at least 0.25 s), a ZMP reference through the support feet and the CoM that makes it
(:mod:`.preview`, Kajita's preview control), swing-foot paths (:mod:`.swing`) and a whole-body
solve per sample (:mod:`.whole_body`); :mod:`.check` then checks the commanded trajectory
without trusting the plan, and :mod:`.dance` puts it together.
"""
